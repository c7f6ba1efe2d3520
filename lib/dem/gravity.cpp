#include "dem/gravity.hpp"

namespace gj::dem {

void add_gravity(System& s, const Eigen::Vector3d& g) {
  if (g.squaredNorm() > 0)
    for (std::size_t m = 0; m < s.awake_grains; ++m)
      if (s.active[s.awake[m]]) s.a.col(s.awake[m]) += g;
}

}  // namespace gj::dem
