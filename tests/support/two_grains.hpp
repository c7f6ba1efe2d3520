#pragma once
// Two grains at x1, x2 with velocities v1, v2 (no spin): the start of every binary-collision test.
#include <Eigen/Core>

#include "core/particles.hpp"

namespace gj::test {

inline ParticleSet two_grains(const Eigen::Vector3d& x1, const Eigen::Vector3d& v1,
                              const Eigen::Vector3d& x2, const Eigen::Vector3d& v2) {
  ParticleSet g;
  g.resize(2);
  g.position.col(0) = x1;
  g.velocity.col(0) = v1;
  g.position.col(1) = x2;
  g.velocity.col(1) = v2;
  return g;
}

}  // namespace gj::test
