#pragma once
// One listed slot of the pair list through the contact law: the step shared by the one-thread
// and the several-thread pair passes (pairs_serial.hpp, pairs_parallel.hpp).
#include <cstddef>
#include <cstdint>

#include "dem/contact.hpp"
#include "dem/pass_view.hpp"
#include "dem/vec4.hpp"

namespace gj::dem {

// The contact between awake grain i and its listed partner j in slot k, within contact
// distance (list_near(), near_filter.hpp): false when apart all the same (either of them
// inactive). Otherwise stores the pair's force (and torque) and spring in its slot and returns
// them in c; a pair that was apart starts from a zero spring. (Always inlined into the pair
// loops, whose registers it shares.)
template <class Law>
[[gnu::always_inline]] inline bool pair_contact(const Law& law, const PassView& s, Eigen::Index i, bool ai,
                                                const PairVec& r_ij, double r2, std::int32_t k, std::int32_t j,
                                                double dt, ContactForce<PairVec>& c) {
  using V = PairVec;
  constexpr int H = Law::history_size;
  if (!ai || !s.active[j]) {
    s.touching[k] = 0;
    return false;
  }
  const bool was_touching = s.touching[k];
  s.touching[k] = 1;
  const V v_ij = get(s.v, i) - get(s.v, j);
  V w_sum = zero_vector<V>();
  if constexpr (Law::needs_spin) w_sum = get(s.w, i) + (j < s.n_grains ? get(s.w, j) : zero_vector<V>());
  V spv = zero_vector<V>();
  double* spring = H ? s.history + static_cast<std::size_t>(k) * H : nullptr;
  if constexpr (H > 0)
    if (was_touching) spv = load3<V>(spring);
  c = law(r_ij, r2, v_ij, w_sum, &spv, dt);
  if constexpr (H > 0) store3(spring, spv);
  put(s.pair_force, k, c.force);
  if constexpr (Law::needs_spin) put(s.pair_torque, k, c.torque);
  return true;
}

}  // namespace gj::dem
