#pragma once
// Hooke's law with Cundall-Strack friction (law_hooke.hpp) for four contacts at once, one AVX2
// register per component (eight, one AVX-512 register each, where the build has AVX-512): lane
// l of each register holds contact l. Each lane does the IEEE operations of
// ContactLaw::operator() on V4 in the same order, and the law's two branches (a spring to turn
// into the tangent plane, a contact that slips) are both computed and then chosen per lane, so
// each contact gets bitwise what the one-contact law gives it (tests/unit/test_kernels.cpp).
// Both pair passes feed it their contacts a register at a time (slot_contacts4,
// pair_contact.hpp; docs/PERFORMANCE.md, "The pair list").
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

// What the law gives N contacts (four or eight).
template <int N>
struct LaneContacts {
  Lanes3<N> force, torque;
  Reg<N> overlap;
};

// ContactLaw<NormalHooke<Clip>, CundallStrack>::operator() for N contacts (a register each) of
// diameter 1 (pair_contact's call), r2 = dot(r_ij, r_ij): the springs are updated in place.
template <int N, bool Clip>
[[gnu::always_inline]] inline LaneContacts<N> contact_lanes(const ContactLaw<NormalHooke<Clip>, CundallStrack>& law,
                                                            const Lanes3<N>& r_ij, Reg<N> r2, const Lanes3<N>& v_ij,
                                                            const Lanes3<N>& w_sum, Lanes3<N>& spring, double dt) {
  using namespace x4;
  using P = Reg<N>;
  const P one = broadcast<N>(1.0), zero = broadcast<N>(0.0);
  const P r = x4::sqrt(r2);
  const Lanes3<N> n = mul(div(one, r), r_ij);
  LaneContacts<N> out;
  out.overlap = sub(one, r);
  const P g_n = dot(v_ij, n);
  P f_n = sub(mul(broadcast<N>(law.normal.kn), out.overlap), mul(broadcast<N>(law.normal.eta_n), g_n));
  if constexpr (Clip) f_n = x4::max(zero, f_n);  // std::max(f_n, 0.0): f_n unless 0 > f_n
  out.force = mul(f_n, n);
  const Lanes3<N> g_t = sub(sub(v_ij, mul(g_n, n)), mul(broadcast<N>(0.5), cross(w_sum, n)));
  // CundallStrack: the spring turned into the tangent plane where it has a length,
  // rotate_into_tangent_plane()
  const P len2 = dot(spring, spring);
  const Lanes3<N> s1 = sub(spring, mul(dot(spring, n), n));
  const P proj2 = dot(s1, s1);
  const Lanes3<N> s2 = mul(x4::sqrt(div(len2, proj2)), s1);
  spring = choose(greater(len2, zero), choose(greater(proj2, zero), s2, s1), spring);
  spring = add(spring, mul(broadcast<N>(dt), g_t));
  const P eta_t = broadcast<N>(law.tangential.eta_t);
  Lanes3<N> f = sub(mul(broadcast<N>(-law.tangential.kt), spring), mul(eta_t, g_t));
  // the Coulomb cap, where |F~_t| exceeds it
  const P cap = mul(broadcast<N>(law.tangential.mu), x4::max(zero, f_n));
  const P f2 = dot(f, f);
  const auto slips = greater(f2, mul(cap, cap));
  const P factor = blend(greater(f2, zero), zero, div(cap, x4::sqrt(f2)));
  const Lanes3<N> f_slip = mul(factor, f);
  const Lanes3<N> held = add(f_slip, mul(eta_t, g_t));
  const P kt = broadcast<N>(law.tangential.kt);
  const Lanes3<N> spring_slip = {div(negate(held.x), kt), div(negate(held.y), kt), div(negate(held.z), kt)};
  f = choose(slips, f_slip, f);
  spring = choose(slips, spring_slip, spring);
  out.force = add(out.force, f);
  out.torque = mul(broadcast<N>(-0.5), cross(n, f));
  return out;
}

#endif

}  // namespace gj::dem
