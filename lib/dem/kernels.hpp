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
  // Four links at once, lane l link l (X4, vec4.hpp): each lane the IEEE operations of the
  // operator above, in its order, so bitwise what it gives each link; one square root and three
  // divisions for the four, where one at a time takes four of each.
  [[nodiscard]] X4 operator()(const X4& r_ab, const X4& v_ab, __m256d rest) const {
    const __m256d r = _mm256_sqrt_pd(x4::dot(r_ab, r_ab));
    const X4 u = {_mm256_div_pd(r_ab.x, r), _mm256_div_pd(r_ab.y, r), _mm256_div_pd(r_ab.z, r)};
    const __m256d m = _mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(kp), _mm256_sub_pd(r, rest)),
                                    _mm256_mul_pd(_mm256_set1_pd(eta_p), x4::dot(v_ab, u)));
    return x4::mul(_mm256_xor_pd(m, _mm256_set1_pd(-0.0)), u);  // (-m) u
  }
#endif
};

}  // namespace gj::dem
