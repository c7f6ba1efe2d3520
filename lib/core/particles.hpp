#pragma once
// A set of particles: positions, velocities and, for frictional scenes only, spins.
// Storage is 3 x N column-major (Eigen::Matrix3Xd), i.e. [N][3] row-major as in H5MD files.
#include <optional>

#include <Eigen/Core>
#include <Eigen/Geometry>

namespace gj {

// The largest position coordinate a run accepts [d]: far beyond any scene, and far from the
// magnitudes where the cell list's integer cell coordinates overflow (demrun's check_state).
inline constexpr double kPositionBound = 1e6;

struct ParticleSet {
  Eigen::Matrix3Xd position;
  Eigen::Matrix3Xd velocity;
  std::optional<Eigen::Matrix3Xd> angular_velocity;  // absent: the scene has no spin

  [[nodiscard]] Eigen::Index size() const { return position.cols(); }
  void resize(Eigen::Index n) {
    position.setZero(3, n);
    velocity.setZero(3, n);
  }
};

}  // namespace gj
