#pragma once
// The scan at the end of a step, per awake particle, on the way through the integration loop
// that ends the step (AB2's, or velocity Verlet's second half-kick: dem/integrate.hpp): the
// grains that leave the zone (dem/scatter.hpp), and whether the disturbance front has come near
// enough to the dormant crystal's cut for a wake (dem/dormant.hpp).
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "dem/dormant.hpp"
#include "dem/scatter.hpp"
#include "dem/system.hpp"

namespace gj::dem {

// What the end of a step found: the grains leaving the zone (awake or dormant, in no particular
// order), and whether the front has come near enough to the cut for a wake.
struct Scan {
  std::vector<std::int32_t> leaving;
  bool wake = false;
};

// The scan itself, per awake particle i (entry m of System::awake) at the end of a step:
// whether it leaves the zone, and whether it is a disturbed particle (a wall particle, or a grain
// off the crystal's velocity by more than wake_tol) beyond h_wake, the height at which the
// front calls for a wake at the end of this step. Only particles that near the cut are tested
// for disturbance; the front itself is found again, exactly, only when a wake is due
// (Simulation::post_step). `v` is where the step's new velocities are (AB2: still in v_prev's
// storage). Plain copies of what it reads, for the hot loops (as Integrate).
struct FrontScan {
  FrontScan(const System& s, const Zone& zone, const WakeFront& f, const double* velocities)
      : x(s.x.data()), v(velocities), r2(zone.radius * zone.radius), z_min(zone.z_min), front(f.on),
        dv_max(f.dv_max), h_wake(f.h_wake), u(f.u), up(f.up), awake_grains(static_cast<std::int64_t>(s.awake_grains)) {}
  const double* x;
  const double* v;
  double r2, z_min;
  bool front;
  double dv_max, h_wake;
  Eigen::Vector3d u, up;
  std::int64_t awake_grains;
  [[nodiscard]] bool leaves(Eigen::Index i) const {
    const double px = x[3 * i], py = x[3 * i + 1];
    return px * px + py * py > r2 || x[3 * i + 2] < z_min;
  }
  [[nodiscard]] double height(Eigen::Index i) const { return up.dot(Eigen::Map<const Eigen::Vector3d>(x + 3 * i)); }
  [[nodiscard]] bool disturbed(std::int64_t m, Eigen::Index i) const {
    return m >= awake_grains || (Eigen::Map<const Eigen::Vector3d>(v + 3 * i) - u).cwiseAbs().maxCoeff() > dv_max;
  }
  [[gnu::always_inline]] void operator()(std::int64_t m, Eigen::Index i, std::vector<std::int32_t>& leaving,
                                         bool& wake) const {
    if (m < awake_grains && leaves(i)) leaving.push_back(static_cast<std::int32_t>(i));
    if (front && height(i) > h_wake && disturbed(m, i)) wake = true;
  }
};

}  // namespace gj::dem
