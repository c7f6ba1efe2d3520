#pragma once
// Hooke's law with Cundall-Strack friction (law_hooke.hpp) for four contacts at once, one AVX2
// register per component: lane l of each register holds contact l. Each lane does the IEEE
// operations of ContactLaw::operator() on V4 in the same order, and the law's two branches
// (a spring to turn into the tangent plane, a contact that slips) are both computed and then
// chosen per lane, so each contact gets bitwise what the one-contact law gives it
// (tests/unit/test_kernels.cpp). Both pair passes feed it their contacts four at a time
// (slot_contacts4, pair_contact.hpp; docs/PERFORMANCE.md, "The pair list").
#include "dem/contact.hpp"
#include "dem/law_hooke.hpp"
#include "dem/vec4.hpp"

#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace gj::dem {

// Whether a law has the four-contact form below (in a build with AVX2).
template <class Law>
inline constexpr bool kHasContact4 = false;

#if defined(__AVX2__)
template <bool Clip>
inline constexpr bool kHasContact4<ContactLaw<NormalHooke<Clip>, CundallStrack>> = true;

// What the law gives four contacts.
struct Contact4 {
  X4 force, torque;
  __m256d overlap;
};

// ContactLaw<NormalHooke<Clip>, CundallStrack>::operator() for four contacts of diameter 1
// (pair_contact's call), r2 = dot(r_ij, r_ij): the springs are updated in place.
template <bool Clip>
[[gnu::always_inline]] inline Contact4 contact4(const ContactLaw<NormalHooke<Clip>, CundallStrack>& law, const X4& r_ij,
                                                __m256d r2, const X4& v_ij, const X4& w_sum, X4& spring, double dt) {
  using namespace x4;
  const __m256d one = _mm256_set1_pd(1.0), zero = _mm256_setzero_pd();
  const __m256d r = _mm256_sqrt_pd(r2);
  const X4 n = mul(_mm256_div_pd(one, r), r_ij);
  Contact4 out;
  out.overlap = sub(one, r);
  const __m256d g_n = dot(v_ij, n);
  __m256d f_n = sub(mul(_mm256_set1_pd(law.normal.kn), out.overlap), mul(_mm256_set1_pd(law.normal.eta_n), g_n));
  if constexpr (Clip) f_n = _mm256_max_pd(zero, f_n);  // std::max(f_n, 0.0): f_n unless 0 > f_n
  out.force = mul(f_n, n);
  const X4 g_t = sub(sub(v_ij, mul(g_n, n)), mul(_mm256_set1_pd(0.5), cross(w_sum, n)));
  // CundallStrack: the spring turned into the tangent plane where it has a length,
  // rotate_into_tangent_plane()
  const __m256d len2 = dot(spring, spring);
  const X4 s1 = sub(spring, mul(dot(spring, n), n));
  const __m256d proj2 = dot(s1, s1);
  const X4 s2 = mul(_mm256_sqrt_pd(_mm256_div_pd(len2, proj2)), s1);
  spring = choose(_mm256_cmp_pd(len2, zero, _CMP_GT_OQ), choose(_mm256_cmp_pd(proj2, zero, _CMP_GT_OQ), s2, s1), spring);
  spring = add(spring, mul(_mm256_set1_pd(dt), g_t));
  const __m256d eta_t = _mm256_set1_pd(law.tangential.eta_t);
  X4 f = sub(mul(_mm256_set1_pd(-law.tangential.kt), spring), mul(eta_t, g_t));
  // the Coulomb cap, where |F~_t| exceeds it
  const __m256d cap = mul(_mm256_set1_pd(law.tangential.mu), _mm256_max_pd(zero, f_n));
  const __m256d f2 = dot(f, f);
  const __m256d slips = _mm256_cmp_pd(f2, mul(cap, cap), _CMP_GT_OQ);
  const __m256d factor =
      _mm256_blendv_pd(zero, _mm256_div_pd(cap, _mm256_sqrt_pd(f2)), _mm256_cmp_pd(f2, zero, _CMP_GT_OQ));
  const X4 f_slip = mul(factor, f);
  const X4 held = add(f_slip, mul(eta_t, g_t));
  const __m256d sign = _mm256_set1_pd(-0.0), kt = _mm256_set1_pd(law.tangential.kt);
  const X4 spring_slip = {_mm256_div_pd(_mm256_xor_pd(held.x, sign), kt), _mm256_div_pd(_mm256_xor_pd(held.y, sign), kt),
                          _mm256_div_pd(_mm256_xor_pd(held.z, sign), kt)};
  f = choose(slips, f_slip, f);
  spring = choose(slips, spring_slip, spring);
  out.force = add(out.force, f);
  out.torque = mul(_mm256_set1_pd(-0.5), cross(n, f));
  return out;
}

#endif

}  // namespace gj::dem
