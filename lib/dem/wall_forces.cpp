#include "dem/wall_forces.hpp"

namespace gj::dem {

void WallForces::fit(const System& s) {
  link_force_.resize(3, static_cast<Eigen::Index>(s.wall.links.size()));
  wall_hit_.resize(3, s.n_wall);
}

void WallForces::links(const System& s) {
  const auto& W = s.wall;
  const auto n_links = static_cast<std::int64_t>(W.links.size());
  const double *x = s.x.data(), *v = s.v.data();
  std::int64_t k = 0;
#if defined(__AVX2__)
  // kLanes at a time (Link on Lanes3, vec4.hpp), bitwise what one at a time gives
  constexpr int L = kLanes;
  for (; k + L <= n_links; k += L) {
    V4 r[L], w[L];
    for (int l = 0; l < L; ++l) {
      const Eigen::Index a = s.n_grains + W.links[k + l][0], b = s.n_grains + W.links[k + l][1];
      r[l] = get(x, a) - get(x, b);
      w[l] = get(v, a) - get(v, b);
    }
    V4 f[L];
    from_lanes(link_(to_lanes<L>(r), to_lanes<L>(w), x4::load<L>(W.rest.data() + k)), f);
    for (int l = 0; l < L; ++l) put(link_force_.data(), k + l, f[l]);
  }
#endif
  for (; k < n_links; ++k) {
    const Eigen::Index a = s.n_grains + W.links[k][0], b = s.n_grains + W.links[k][1];
    const PairVec r_ab = get(x, a) - get(x, b), v_ab = get(v, a) - get(v, b);  // (PairVec: not an Eigen expression)
    put(link_force_.data(), k, link_(r_ab, v_ab, W.rest[k]));
  }
}

void WallForces::sum_hits(System& s) const {
  s.target_force.setZero();
  for (Eigen::Index q = 0; q < s.n_wall; ++q) s.target_force += wall_hit_.col(q);
}

void WallForces::serial(System& s) {
  const Eigen::Index ng = s.n_grains;
  s.target_force.setZero();
  for (Eigen::Index q = 0; q < s.n_wall; ++q) s.target_force += s.a.col(ng + q) * kMass;
  links(s);
  double* a = s.a.data();
  for (Eigen::Index q = 0; q < s.n_wall; ++q) put(a, ng + q, get(a, ng + q) + on(s, q) / kMass);
}

}  // namespace gj::dem
