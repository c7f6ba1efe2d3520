#pragma once
// The pair pass on one thread: the forces of every listed pair in contact, summed into each
// particle's acceleration in the same order of additions as the several-thread pass and its
// gather (pairs_parallel.hpp), so that the two are bitwise the same.
#include <algorithm>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "dem/contact.hpp"
#include "dem/near_filter.hpp"
#include "dem/pair_contact.hpp"
#include "dem/pass_view.hpp"
#include "dem/system.hpp"
#include "dem/vec4.hpp"

namespace gj::dem {

// One thread: each pair's force goes straight to both particles (the partner gets it with the
// opposite sign, its torque as it is). Rows are visited in ascending i and every partner j > i,
// so each particle receives its reverse pairs in ascending slot order and before its own row:
// a_p = (own sum + reverse sum) / m is bitwise what the parallel pass and gather give.
// Precondition: a and alpha of every listed particle are zero. The integration step zeroes
// each particle's storage for the next acceleration as it reads the last one (Simulation::
// Integrate), so no separate pass over the awake particles is needed here.
//
// The slots within contact distance (list_near over all of them) are visited in one loop over
// all rows, each slot's row read from `rows` (SlotRows; rows are short, and a loop per row
// pays a mispredicted exit for each): i's own sum is kept in own_f_ and own_t_ (their storage
// zero between passes) and finished after the loop, a_i = (own + reverse) / m in the same
// order of additions as a loop per row. Only the rows that had a contact are zeroed again
// afterwards (most have none, and rewriting their zeros costs a store per grain): the loop
// notes each row as its first contact arrives (the contacts come in slot order, so a row's
// contacts are consecutive). The wall's tethers and links follow (WallForces::serial). Each
// contact's force and torque also go to its slot only where System::pair_records is set: on one
// thread nothing but the contact virial reads them there.
template <class Law>
class SerialPairs {
 public:
  using V = PairVec;
  void run(const Law& law, System& sys, double dt, const SlotRows& rows) {
    if (sys.pair_records)
      pass<true>(law, sys, dt, rows);
    else
      pass<false>(law, sys, dt, rows);
  }

 private:
  template <bool Records>
  void pass(const Law& law, System& sys, double dt, const SlotRows& rows) {
    if (own_f_.cols() != sys.n_grains) {  // (zero between passes)
      own_f_.setZero(4, sys.n_grains);
      if constexpr (Law::needs_spin) own_t_.setZero(4, sys.n_grains);
    }
    const PassView s(sys, Law::needs_spin);
    const Eigen::Index ng = s.n_grains;
    const std::int32_t* awake = sys.awake.data();
    const std::int32_t* row_of = rows.data();
    double* own_f = own_f_.data();
    double* own_t = Law::needs_spin ? own_t_.data() : nullptr;
    const std::size_t n_awake = sys.awake.size(), n_awake_grains = sys.awake_grains;
    const auto n_slots = static_cast<std::int32_t>(sys.list.size());
    std::int64_t contacts = 0;
    double max_overlap = 0;
    ContactForce<V> c;
    near_.resize(static_cast<std::size_t>(n_slots));
    std::int32_t* const listed = near_.data();
    const std::int32_t n_near = list_near<Law>(s, row_of, 0, n_slots, listed);
    hit_.resize(static_cast<std::size_t>(ng) + 1);  // (one past: each contact writes its entry)
    std::int32_t* const hit = hit_.data();  // the rows with a contact, each once
    std::int32_t n_hit = 0, last_i = -1;
    // Each contact's force to i's own sum and, opposite, to j; its torque to both.
    auto add = [&](std::int32_t /*k*/, std::int32_t i, std::int32_t j, const V& force, const V& torque) {
      hit[n_hit] = i;  // (kept where i is new: no branch)
      n_hit += i != last_i;
      last_i = i;
      put4(own_f, i, get4(own_f, i) + force);
      put(s.a, j, get(s.a, j) - force);
      if constexpr (Law::needs_spin) {
        put4(own_t, i, get4(own_t, i) + torque);
        if (j < ng) put(s.alpha, j, get(s.alpha, j) + torque);
      }
    };
#if defined(__AVX2__)
    if constexpr (kHasContact4<Law>)  // (four contacts at a time, each added as it comes)
      contacts = slot_contacts4<Law, Records>(law, s, row_of, listed, n_near, dt, max_overlap, add);
#endif
    if constexpr (!kHasContact4<Law>)
      for (std::int32_t h = 0; h < n_near; ++h) {
        const std::int32_t k = listed[h], i = row_of[k], j = s.partner[k];
        const V r_ij = get(s.x, i) - get(s.x, j);
        if (!pair_contact<Law, Records>(law, s, i, s.active[i], r_ij, dot(r_ij, r_ij), k, j, dt, c)) continue;
        add(k, i, j, c.force, c.torque);
        ++contacts;
        max_overlap = std::max(max_overlap, c.overlap);
      }
    for (std::size_t m = 0; m < n_awake_grains; ++m) {
      const Eigen::Index i = awake[m];
#if defined(__AVX512F__)
      // eight consecutive grains at once (close8): awake ascends without repeats, so entries m
      // to m + 7 are grains i to i + 7 exactly where the last is i + 7
      if (m + 8 <= n_awake_grains && awake[m + 7] == i + 7) {
        close8(s.a, own_f, i, kMass);
        if constexpr (Law::needs_spin) close8(s.alpha, own_t, i, kInertia);
        m += 7;
        continue;
      }
#endif
      put(s.a, i, (get4(own_f, i) + get(s.a, i)) / kMass);
      if constexpr (Law::needs_spin) put(s.alpha, i, (get4(own_t, i) + get(s.alpha, i)) / kInertia);
    }
    for (std::int32_t h = 0; h < n_hit; ++h) {
      put4(own_f, hit[h], zero_vector<V>());
      if constexpr (Law::needs_spin) put4(own_t, hit[h], zero_vector<V>());
    }
    for (auto m = n_awake_grains; m < n_awake; ++m)  // the wall: reverse pairs only
      col(s.a, awake[m]) = (Vec3::Zero() + col(s.a, awake[m])) / kMass;
    sys.contacts = contacts;
    sys.max_overlap = max_overlap;
    sys.gathered = 0;
  }

#if defined(__AVX512F__)
  // p_q = (own_q + p_q) / m for the eight grains q = i .. i + 7: p's 24 consecutive doubles
  // (three per grain), own's eight padded records (four per grain) packed into three registers
  // without their padding. The same addition and division per component as one grain at a time,
  // so the same bits, with three divisions for eight grains where one at a time takes eight.
  [[gnu::always_inline]] static void close8(double* p, const double* own, Eigen::Index i, double m) {
    const double* o = own + 4 * i;
    p += 3 * i;
    const __m512d o0 = _mm512_loadu_pd(o), o1 = _mm512_loadu_pd(o + 8), o2 = _mm512_loadu_pd(o + 16),
                  o3 = _mm512_loadu_pd(o + 24);
    const __m512d c0 = _mm512_permutex2var_pd(o0, _mm512_setr_epi64(0, 1, 2, 4, 5, 6, 8, 9), o1);
    const __m512d c1 = _mm512_permutex2var_pd(o1, _mm512_setr_epi64(2, 4, 5, 6, 8, 9, 10, 12), o2);
    const __m512d c2 = _mm512_permutex2var_pd(o2, _mm512_setr_epi64(5, 6, 8, 9, 10, 12, 13, 14), o3);
    const __m512d mv = _mm512_set1_pd(m);
    _mm512_storeu_pd(p, _mm512_div_pd(_mm512_add_pd(c0, _mm512_loadu_pd(p)), mv));
    _mm512_storeu_pd(p + 8, _mm512_div_pd(_mm512_add_pd(c1, _mm512_loadu_pd(p + 8)), mv));
    _mm512_storeu_pd(p + 16, _mm512_div_pd(_mm512_add_pd(c2, _mm512_loadu_pd(p + 16)), mv));
  }
#endif
  Eigen::Matrix4Xd own_f_, own_t_;  // each grain's own sum, a padded record each (get4, put4; zero between passes)
  std::vector<std::int32_t> near_;  // list_near's list
  std::vector<std::int32_t> hit_;   // the rows with a contact in this pass
};

}  // namespace gj::dem
