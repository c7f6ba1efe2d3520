#pragma once
// The pair pass on several threads, one OpenMP region per call. Thread t of T takes ranges t,
// t + T, ... of the awake grains' rows (range_split.hpp: in practice one range per thread),
// each visited in ascending order as with one thread:
// 1. Pair pass: each pair's force on i (and torque) is stored in its slot and added to i's own
//    sum. The opposite force goes straight to the partner j, as with one thread, when j is
//    direct (RangeSplit::direct: every pair in which j is the partner, and j's own row, lie in
//    the same range, so one thread adds them in slot order and j's row finishes it,
//    a_j = (own + reverse) / m). The others (partners on both sides of a cut) and the wall
//    keep their own sum in a.
// 2. Gather, over those others only, each range's as soon as the pair passes it reads are done:
//    each sums the pairs where it is the partner, with the opposite force, in slot order, and
//    adds its own sum; a wall particle then its tether and links (computed by the first
//    thread done with its pair passes, on the wall's new state), as WallForces::serial does.
// Either way the result is bitwise the one-thread result (pairs_serial.hpp), and Newton's third
// law holds exactly, wherever the ranges are cut. Each range's work is timed (the links, done by
// whichever thread is free first, are not counted) for the next cuts.
//
// With a StepWork (ForceEngine::step_and_compute), the step's integration is handed in and
// runs in the same region: each thread first integrates the particles of its own ranges (range
// 0 the wall first), in ascending order, telling how far it has come (range_flags.hpp), and goes
// on to its rows. A row needs the new state of its partners only, all of them later grains or
// wall particles: before its distances are tested, a range waits only for the particles of
// other ranges that its rows reach (RangeSplit::waits), the first grains above the cut, which
// their thread integrates first, and the wall. One region instead of two (the integration's
// and the forces') is what makes two threads fast (docs/PERFORMANCE.md, "The thread split").
#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "core/threads.hpp"
#include "dem/contact.hpp"
#include "dem/engine.hpp"
#include "dem/near_filter.hpp"
#include "dem/pair_contact.hpp"
#include "dem/pass_view.hpp"
#include "dem/range_flags.hpp"
#include "dem/range_split.hpp"
#include "dem/system.hpp"
#include "dem/vec4.hpp"
#include "dem/wall_forces.hpp"

namespace gj::dem {

template <class Law>
class ParallelPairs {
 public:
  using V = PairVec;
  // The forces of `law` into sys (split remade for the current list and `threads` ranges,
  // rows_of current), and with `work` the step's integration before them.
  void run(const Law& law, WallForces& wall, RangeSplit& split, const SlotRows& rows_of, System& sys,
           double step_dt, int threads, StepWork* work) {
    split.update(sys, threads);
    if (static_cast<int>(ready_.size()) < split.n_ranges + 1) ready_ = std::vector<Flag>(split.n_ranges + 1);
    if (static_cast<int>(paired_.size()) < split.n_ranges) paired_ = std::vector<Flag>(split.n_ranges);
    const PassView shared(sys, Law::needs_spin);
    const Eigen::Index ng = sys.n_grains;
    const std::int32_t* awake = sys.awake.data();
    const auto n_rows = static_cast<std::int64_t>(sys.awake_grains), n_awake = static_cast<std::int64_t>(sys.awake.size());
    const char* direct_of = split.direct.data();
    const std::int64_t* rows = split.rows.data();
    const int n_ranges = split.n_ranges;
    Busy* busy = split.busy.data();
    const std::vector<Wait>* waits = split.waits.data();
    const std::int64_t* first_need = split.first_need.data();
    const std::int32_t* slots = split.slots.data();
    const std::int32_t* row_of = rows_of.data();
    near_.resize(sys.list.size() + static_cast<std::size_t>(n_ranges));  // (each range's list 1 longer)
    std::int32_t* near = near_.data();
    const std::vector<std::int32_t>* gathered = split.gathered.data();
    Flag* ready = ready_.data();
    Flag* paired = paired_.data();
    Flag& linked = linked_;
    Flag& links_taken = links_taken_;
    const std::vector<int>* gather_waits = split.gather_waits.data();
    const std::int64_t pass = work ? ++passes_ : 0, call = ++calls_;
    std::int64_t contacts = 0;
    double max_overlap = 0;
    using Clock = std::chrono::steady_clock;
#pragma omp parallel reduction(+ : contacts) reduction(max : max_overlap)
    {
      // Private copies: a store through the char flags may alias anything shared.
      const PassView s = shared;
      const double dt = step_dt;
      const char* direct = direct_of;
      const Team in_team = this_team();
      const int team = in_team.size, me = in_team.me;
      // The stage handed in (step_and_compute): the step's integration, each thread taking the
      // particles of its own ranges (range 0 the wall first) in ascending order and telling
      // how far it has come (ready), so that the pair passes below wait only for what they read.
      if (work) {
        for (int r = me; r < n_ranges; r += team) {
          const auto t0 = Clock::now();
          if (r == 0) {
            work->integrate(n_rows, n_awake, me);
            report(ready[n_ranges], pass, 1);
          }
          report(ready[r], pass, 0);
          // In two pieces: first what the other ranges wait for, then the rest. (Each piece
          // costs a search of the runs and splits one, so two pieces beat blocks:
          // docs/PERFORMANCE.md, "The thread split".)
          const auto m_first = std::min(rows[r] + first_need[r], rows[r + 1]);
          if (m_first > rows[r]) {
            work->integrate(rows[r], m_first, me);
            report(ready[r], pass, m_first - rows[r]);
          }
          if (rows[r + 1] > m_first) {
            work->integrate(m_first, rows[r + 1], me);
            report(ready[r], pass, rows[r + 1] - rows[r]);
          }
          busy[r].seconds += std::chrono::duration<double>(Clock::now() - t0).count();
        }
      }
      ContactForce<V> c;
      for (int r = me; r < n_ranges; r += team) {
        // The partners' new state first (RangeSplit::waits), then the distances of the range's
        // slots (list_near), then each row's listed slots in slot order. (The busy times leave
        // the waits out: they measure a range's work, which the next cuts share out.)
        if (work)
          for (const Wait& w : waits[r]) await(ready[w.range], pass, w.need);
        const auto t0 = Clock::now();
        std::int32_t* const listed = near + slots[r] + r;
        const std::int32_t n_near = list_near<Law>(s, row_of, slots[r], slots[r + 1], listed);
        listed[n_near] = std::numeric_limits<std::int32_t>::max();  // (a sentinel past the last)
#if defined(__AVX2__)
        // (the contacts first, four at a time, into their slots: the rows add what they hold)
        if constexpr (kHasContact4<Law>) contacts += slot_contacts4(law, s, row_of, listed, n_near, dt, max_overlap);
#endif
        const std::int32_t* h = listed;
        for (auto m = rows[r]; m < rows[r + 1]; ++m) {
          const Eigen::Index i = awake[m];
          const bool ai = s.active[i];
          const V x_i = get(s.x, i);
          V f_i = zero_vector<V>(), t_i = zero_vector<V>();  // the sum over i's own pairs, in slot order
          for (const auto k1 = s.start[i + 1]; *h < k1; ++h) {
            const std::int32_t k = *h, j = s.partner[k];
            if constexpr (kHasContact4<Law>) {
              if (!s.touching[k]) continue;
              c.force = get4(s.pair_force, k);
              c.torque = get4(s.pair_torque, k);
            } else {
              const V r_ij = x_i - get(s.x, j);
              if (!pair_contact(law, s, i, ai, r_ij, dot(r_ij, r_ij), k, j, dt, c)) continue;
              ++contacts;
              max_overlap = std::max(max_overlap, c.overlap);
            }
            f_i += c.force;
            if (direct[j]) {  // (only grains are direct)
              put(s.a, j, get(s.a, j) - c.force);
              if constexpr (Law::needs_spin) put(s.alpha, j, get(s.alpha, j) + c.torque);
            }
            if constexpr (Law::needs_spin) t_i += c.torque;
          }
          if (direct[i]) {  // every reverse pair has arrived
            put(s.a, i, (f_i + get(s.a, i)) / kMass);
            if constexpr (Law::needs_spin) put(s.alpha, i, (t_i + get(s.alpha, i)) / kInertia);
          } else {  // the own sum for now: the gather adds the reverse pairs and divides by m
            put(s.a, i, f_i);
            if constexpr (Law::needs_spin) put(s.alpha, i, t_i);
          }
        }
        report(paired[r], call, 1);
        busy[r].seconds += std::chrono::duration<double>(Clock::now() - t0).count();
      }
      if (work) work->dormant(me, team);
      // The links, on the wall's new state, by the first thread done with its pair passes: the
      // other one is then still in its pass, which a gather may need. (Done before the thread's
      // pass by range 0's thread, which integrates the wall, the links would make the other
      // thread's gather wait for range 0's pass: docs/PERFORMANCE.md, "The thread split".) The
      // first to take them in this call finds a number from an earlier call there.
      if (links_taken.done.exchange(call, std::memory_order_relaxed) < call) {
        if (work) await(ready[n_ranges], pass, 1);
        wall.links(sys);
        report(linked, call, 1);
      }
      // The gather, no barrier before it: each range waits for the pair passes it reads
      // (RangeSplit::gather_waits), which every thread runs before any gather of its own. A
      // barrier would make each thread wait for the slower one twice a step, before and after
      // the gather (docs/PERFORMANCE.md, "The thread split"). Every touching slot of those
      // passes holds its force then (the others hold nothing meaningful: skipped, which is
      // bitwise the same as adding the zeros they stand for).
      for (int r = me; r < n_ranges; r += team) {
        // (a range that gathers wall particles, which come last, needs the links, done after the
        // wall's integration, which zeroes the storage written here)
        if (!gathered[r].empty() && gathered[r].back() >= ng) await(linked, call, 1);
        for (const int o : gather_waits[r]) await(paired[o], call, 1);
        const auto t0 = Clock::now();
        for (const Eigen::Index p : gathered[r]) {
          const bool grain = p < ng;
          Vec3 f = Vec3::Zero(), t = Vec3::Zero();
          for (auto m = s.rstart[p]; m < s.rstart[p + 1]; ++m) {
            const auto k = s.rslot[m];
            if (!s.touching[k]) continue;
            f -= col4(s.pair_force, k);
            if constexpr (Law::needs_spin) t += col4(s.pair_torque, k);
          }
          col(s.a, p) = ((grain ? Vec3(col(s.a, p)) : Vec3::Zero()) + f) / kMass;
          if constexpr (Law::needs_spin)
            if (grain) col(s.alpha, p) = (Vec3(col(s.alpha, p)) + t) / kInertia;
          if (!grain) {  // the grains' push, then the tether and links
            wall.hit(p - ng) = col(s.a, p) * kMass;
            put(s.a, p, get(s.a, p) + wall.on(sys, p - ng) / kMass);
          }
        }
        busy[r].seconds += std::chrono::duration<double>(Clock::now() - t0).count();
      }
    }
    wall.sum_hits(sys);
    sys.contacts = contacts;
    sys.max_overlap = max_overlap;
    sys.gathered = split.n_gathered;
  }

 private:
  // How far the integration of a range (or of the wall, entry n_ranges) has come in this call
  // with a StepWork: (passes_ << 32) | entries done. The same for a range's pair pass, paired_,
  // and the links, linked_: (calls_ << 32) | 1 once done; links_taken_ holds calls_ itself.
  std::vector<Flag> ready_;        // per range, and the wall
  std::vector<Flag> paired_;       // per range: its pair pass is done
  Flag linked_;                    // the links are done
  Flag links_taken_;               // the last call whose links a thread has taken
  std::int64_t passes_ = 0;        // calls with a StepWork so far
  std::int64_t calls_ = 0;         // calls so far
  std::vector<std::int32_t> near_;  // list_near's lists: one per range, each 1 longer
};

}  // namespace gj::dem
