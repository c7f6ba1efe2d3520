#pragma once
// One listed slot of the pair list through the contact law: the step shared by the one-thread
// and the several-thread pair passes (pairs_serial.hpp, pairs_parallel.hpp).
#include <cstddef>
#include <cstdint>
#include <cstring>

#include "dem/contact.hpp"
#include "dem/contact4.hpp"
#include "dem/pass_view.hpp"
#include "dem/vec4.hpp"

namespace gj::dem {

// What the law reads of the contact in slot k (grain i, partner j) besides r_ij: the relative
// velocity, the sum of the spins and the spring carried from the last step, zero for a pair that
// was apart; the slot's flag is set (pair_contact, slot_contacts4). A wall particle has no spin:
// its column of System::w stays zero, so the sum needs no test of j's kind.
struct SlotInput {
  PairVec v_ij, w_sum, spring;
};
template <class Law>
[[gnu::always_inline]] inline SlotInput slot_input(const PassView& s, Eigen::Index i, std::int32_t j, std::int32_t k) {
  using V = PairVec;
  constexpr int H = Law::history_size;
  SlotInput in{get(s.v, i) - get(s.v, j), zero_vector<V>(), zero_vector<V>()};
  if constexpr (Law::needs_spin) in.w_sum = get(s.w, i) + get(s.w, j);
  if constexpr (H > 0)
    in.spring = load3_if<V>(s.history + static_cast<std::size_t>(k) * history_stride(H), s.touching[k] != 0);
  s.touching[k] = 1;
  return in;
}
// A contact's spring into slot k, and with Records its force and torque (System::pair_records).
template <class Law, bool Records>
[[gnu::always_inline]] inline void store_slot(const PassView& s, std::int32_t k, const PairVec& spring,
                                              const PairVec& force, const PairVec& torque) {
  constexpr int H = Law::history_size;
  if constexpr (H > 0) store_padded(s.history + static_cast<std::size_t>(k) * history_stride(H), spring);
  if constexpr (Records) {
    put4(s.pair_force, k, force);
    if constexpr (Law::needs_spin) put4(s.pair_torque, k, torque);
  }
}

// The contact between awake grain i and its listed partner j in slot k, within contact
// distance (list_near(), near_filter.hpp): false when apart all the same (either of them
// inactive). Otherwise stores the pair's spring (and with Records its force and torque) in its
// slot and returns them in c; a pair that was apart starts from a zero spring. (Always inlined
// into the pair loops, whose registers it shares.)
template <class Law, bool Records = true>
[[gnu::always_inline]] inline bool pair_contact(const Law& law, const PassView& s, Eigen::Index i, bool ai,
                                                const PairVec& r_ij, double r2, std::int32_t k, std::int32_t j,
                                                double dt, ContactForce<PairVec>& c) {
  if (!ai || !s.active[j]) {
    s.touching[k] = 0;
    return false;
  }
  SlotInput in = slot_input<Law>(s, i, j, k);
  c = law(r_ij, r2, in.v_ij, in.w_sum, &in.spring, dt);
  store_slot<Law, Records>(s, k, in.spring, c.force, c.torque);
  return true;
}

#if defined(__AVX2__)
// pair_contact() for each listed slot listed[0 .. n) (list_near(); row_of: each slot's row), for
// a law with a four-contact form (contact4.hpp): the contacts kLanes at a time (vec4.hpp: four, or
// eight with AVX-512), the last ones (fewer than that) one by one. Each contact's spring (and
// with Records its force and torque) is stored in its slot and its flag set; a slot whose
// grains are not both active gets its flag cleared. The pair loops then add the stored forces in their own order
// (pairs_serial.hpp, pairs_parallel.hpp). Returns the number of contacts; max_overlap becomes
// the largest of it and their overlaps (as std::max over them in slot order: the same value).
// Each contact is also handed to `add(k, i, j, force, torque)`, in slot order, as soon as it is
// computed (the one-thread pass sums there).
struct NoAdd {
  void operator()(std::int32_t, std::int32_t, std::int32_t, const PairVec&, const PairVec&) const {}
};
template <class Law, bool Records = true, class Add = NoAdd>
inline std::int64_t slot_contacts4(const Law& law, const PassView& s, const std::int32_t* row_of,
                                   const std::int32_t* listed, std::int32_t n, double dt, double& max_overlap,
                                   const Add& add = {}) {
  static_assert(kHasContact4<Law> && Law::needs_spin && Law::history_size == 3);
  using V = PairVec;
  constexpr int L = kLanes;
  Reg<L> overlap = x4::broadcast<L>(max_overlap);  // each lane std::max(its maximum, overlap)
  std::int32_t batch[L], bi[L], bj[L];  // each contact's slot and its two particles
  std::int64_t contacts = 0;
  int b = 0;
  ContactForce<V> c;
  for (std::int32_t h = 0; h < n; ++h) {
    const std::int32_t k = listed[h], i = row_of[k], j = s.partner[k];
    if (!s.active[i] || !s.active[j]) {
      s.touching[k] = 0;
      continue;
    }
    batch[b] = k, bi[b] = i, bj[b] = j;
    if (++b < L) continue;
    b = 0;
    V r[L], g[L], w[L], sp[L];
    for (int l = 0; l < L; ++l) {
      const std::int32_t kl = batch[l], il = bi[l], jl = bj[l];
      r[l] = get(s.x, il) - get(s.x, jl);
      const SlotInput in = slot_input<Law>(s, il, jl, kl);
      g[l] = in.v_ij, w[l] = in.w_sum, sp[l] = in.spring;
    }
    const Lanes3<L> r_ij = to_lanes<L>(r);
    Lanes3<L> spring = to_lanes<L>(sp);
    const LaneContacts<L> cl =
        contact_lanes<L>(law, r_ij, x4::dot(r_ij, r_ij), to_lanes<L>(g), to_lanes<L>(w), spring, dt);
    overlap = x4::max(cl.overlap, overlap);  // (std::max(m, o) is o where o > m)
    V f[L], t[L];
    from_lanes(cl.force, f);
    from_lanes(cl.torque, t);
    from_lanes(spring, sp);
    for (int l = 0; l < L; ++l) {
      const std::int32_t kl = batch[l];
      store_slot<Law, Records>(s, kl, sp[l], f[l], t[l]);
      add(kl, bi[l], bj[l], f[l], t[l]);
    }
    contacts += L;
  }
  alignas(64) double lanes[L];
  std::memcpy(lanes, &overlap, sizeof overlap);
  for (const double o : lanes) max_overlap = std::max(max_overlap, o);
  for (int l = 0; l < b; ++l) {
    const std::int32_t k = batch[l], i = bi[l], j = bj[l];
    const V r_ij = get(s.x, i) - get(s.x, j);
    pair_contact<Law, Records>(law, s, i, true, r_ij, dot(r_ij, r_ij), k, j, dt, c);
    add(k, i, j, c.force, c.torque);
    max_overlap = std::max(max_overlap, c.overlap);
    ++contacts;
  }
  return contacts;
}
#endif

}  // namespace gj::dem
