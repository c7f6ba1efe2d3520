#pragma once
// The wall's own forces: each wall particle's tether to its anchor and the links between
// neighbouring wall particles (kernels.hpp), summed per wall particle in a fixed order, and the
// grains' push on the wall (System::target_force). No contact law: compiled once
// (wall_forces.cpp), but for the sum of one particle, which the several-thread gather calls
// per wall particle and inlines.
#include <cstdint>

#include <Eigen/Core>

#include "dem/kernels.hpp"
#include "dem/pass_view.hpp"
#include "dem/system.hpp"
#include "dem/vec4.hpp"

namespace gj::dem {

class WallForces {
 public:
  WallForces(Tether tether, Link link) : tether_(tether), link_(link) {}

  // The scratch arrays at the System's numbers of links and wall particles.
  void fit(const System& s);
  // The force of every link on its first particle (links[k][0]), each link once.
  void links(const System& s);
  // Wall particle q's tether and links (links() done), summed in a fixed order.
  [[nodiscard]] PairVec on(const System& s, Eigen::Index q) const {
    const auto& W = s.wall;
    const Eigen::Index p = s.n_grains + q;
    PairVec f = tether_(get(s.x.data(), p), get(W.anchor.data(), q), get(s.v.data(), p));
    for (auto m = W.lstart[q]; m < W.lstart[q + 1]; ++m) {
      const auto [k, sign] = W.lentries[m];
      f += static_cast<double>(sign) * get(link_force_.data(), k);
    }
    return f;
  }
  // The grains' force on wall particle q, kept by the several-thread gather for target_force.
  [[nodiscard]] auto hit(Eigen::Index q) { return wall_hit_.col(q); }
  // s.target_force: the sum of the hits, q ascending.
  void sum_hits(System& s) const;
  // The wall on one thread, a holding the grains' push on each wall particle: target_force
  // from it, each link once, then per wall particle its tether and links added to a.
  void serial(System& s);

 private:
  Tether tether_;
  Link link_;
  Eigen::Matrix3Xd link_force_;  // scratch: the force on links[k][0] of each link
  Eigen::Matrix3Xd wall_hit_;    // scratch: the grains' force on each wall particle
};

}  // namespace gj::dem
