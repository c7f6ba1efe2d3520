#pragma once
// Contact and wall kernels (docs/MODEL.md, "Contact law" and "Scene"): small value types with their
// parameters precomputed and static capability flags, pure functions of (parameters, geometry)
// returning forces, used by grain-grain and grain-wall contacts alike. The contact laws have a
// header each (law_hooke.hpp, law_hertz_mindlin.hpp) on contact.hpp; here the wall's tether and
// link. Units: d, m, u0 (forces in m u0^2/d, lengths in d).
#include <cmath>

#include "dem/contact.hpp"
#include "dem/law_hooke.hpp"
#include "dem/vec4.hpp"

namespace gj::dem {

// A wall particle's tether to its anchor: F = -k_p (x - x_anchor) - eta_p v.
struct Tether {
  double kp, eta_p;
  template <class V>  // Vec3, or V4 (vec4.hpp)
  [[nodiscard]] V operator()(const V& x, const V& anchor, const V& v) const {
    return -kp * (x - anchor) - eta_p * v;
  }
};

// A link between neighbouring wall particles a and b, a central spring-dashpot of rest length L:
//   F_a = -[k_p (|r_ab| - L) + eta_p (v_ab . u)] u,  u = r_ab/|r_ab|,  F_b = -F_a.
struct Link {
  double kp, eta_p;
  template <class V>  // Vec3, or V4 (vec4.hpp)
  [[nodiscard]] V operator()(const V& r_ab, const V& v_ab, double rest) const {
    const double r = std::sqrt(dot(r_ab, r_ab));  // (Eigen's norm())
    const V u = r_ab / r;
    return -(kp * (r - rest) + eta_p * dot(v_ab, u)) * u;
  }
#if defined(__AVX2__)
  // N links at once (four, or eight with AVX-512), lane l link l (Lanes3, vec4.hpp): each lane
  // the IEEE operations of the operator above, in its order, so bitwise what it gives each
  // link; one square root and three divisions for the N, where one at a time takes N of each.
  template <int N>
  [[nodiscard]] Lanes3<N> operator()(const Lanes3<N>& r_ab, const Lanes3<N>& v_ab, Reg<N> rest) const {
    using namespace x4;
    const Reg<N> r = x4::sqrt(dot(r_ab, r_ab));
    const Lanes3<N> u = {div(r_ab.x, r), div(r_ab.y, r), div(r_ab.z, r)};
    const Reg<N> m = add(mul(broadcast<N>(kp), sub(r, rest)), mul(broadcast<N>(eta_p), dot(v_ab, u)));
    return mul(negate(m), u);  // (-m) u
  }
#endif
};

}  // namespace gj::dem
