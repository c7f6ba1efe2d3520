#include "dem/range_split.hpp"

#include <algorithm>
#include <chrono>
#include <span>

#include "core/threads.hpp"
#include "dem/balance.hpp"
#include "dem/engine.hpp"

namespace gj::dem {

void RangeSplit::update(const System& sys, int ranges) {
  RangeSplit& sp = *this;
  if (sp.version == sys.list_version && sp.n_ranges == ranges) return;
  const auto& L = sys.list;
  const auto n_rows = static_cast<std::int64_t>(sys.awake_grains);
  const Eigen::Index ng = sys.n_grains;
  const std::span<const std::int32_t> grains(sys.awake.data(), sys.awake_grains);
  if (sp.n_ranges == ranges && sp.version >= 0) {
    std::vector<double> density(ranges);
    for (int c = 0; c < ranges; ++c)
      density[c] = sp.busy[c].seconds / static_cast<double>(std::max<std::int64_t>(sp.rows[c + 1] - sp.rows[c], 1));
    sp.rows = balance_rows(grains, sp.first, density, std::max<std::int64_t>(64, n_rows / (8 * ranges)));
  } else {
    sp.rows = equal_rows(n_rows, ranges);
  }
  sp.version = sys.list_version;
  sp.n_ranges = ranges;
  sp.first.resize(ranges + 1);
  for (int c = 0; c <= ranges; ++c)
    sp.first[c] = c == 0 ? 0 : sp.rows[c] < n_rows ? grains[sp.rows[c]] : static_cast<std::int32_t>(ng);
  sp.busy.assign(ranges, Busy{});
  std::vector<std::int32_t>& first_slot = sp.slots;  // rows ascend, so each range's slots are contiguous
  first_slot.resize(ranges + 1);
  for (int c = 0; c <= ranges; ++c)
    first_slot[c] = sp.rows[c] < n_rows ? L.start[sys.awake[sp.rows[c]]] : static_cast<std::int32_t>(L.size());
  auto range_of_slot = [&](std::int32_t k) {
    int c = 0;
    while (k >= first_slot[c + 1]) ++c;
    return c;
  };
  auto range_of_grain = [&](std::int32_t j) {
    int c = 0;
    while (c + 1 < ranges && j >= sp.first[c + 1]) ++c;
    return c;
  };
  sp.direct.assign(sys.size(), 0);
  sp.gathered.assign(ranges, {});
  sp.waits.assign(ranges, {});
  // (the ranges in parallel: each writes its own rows' flags, gathered and waits only)
#pragma omp parallel for schedule(static)
  for (int c = 0; c < ranges; ++c) {
    std::vector<std::int64_t> needed(ranges + 1, 0);  // per range, and the wall: entries waited for
    auto wait_for = [&](int r, std::int64_t need) {
      if (r != c) needed[r] = std::max(needed[r], need);
    };
    for (auto m = sp.rows[c]; m < sp.rows[c + 1]; ++m) {
      const auto p = sys.awake[m];
      const auto r0 = L.rstart[p], r1 = L.rstart[p + 1];
      const bool is_direct = r0 == r1 || (range_of_slot(L.rslot[r0]) == c && range_of_slot(L.rslot[r1 - 1]) == c);
      sp.direct[p] = is_direct;
      if (!is_direct) sp.gathered[c].push_back(p);
      // The ranges this row reaches: partners ascend, grains first, then wall particles.
      const auto k0 = L.start[p], k1 = L.start[p + 1];
      if (k0 == k1) continue;
      const auto* wall_from = std::lower_bound(L.partner.data() + k0, L.partner.data() + k1, static_cast<std::int32_t>(ng));
      if (wall_from != L.partner.data() + k1) wait_for(ranges, 1);
      if (wall_from == L.partner.data() + k0) continue;
      // The ranges up to that of the last grain partner; of that one, the entries up to it.
      const auto last = wall_from[-1];
      const int r_last = range_of_grain(last);
      if (r_last == c) continue;
      for (int r = c + 1; r < r_last; ++r) wait_for(r, sp.rows[r + 1] - sp.rows[r]);
      const auto at = std::lower_bound(grains.begin(), grains.end(), last) - grains.begin();
      wait_for(r_last, at + 1 - sp.rows[r_last]);
    }
    for (int r = 0; r <= ranges; ++r)
      if (needed[r] > 0) sp.waits[c].push_back({r, needed[r]});
  }
  for (auto m = sys.awake_grains; m < sys.awake.size(); ++m) {  // the wall (after the grains)
    const auto p = sys.awake[m];
    const int c = L.rstart[p] < L.rstart[p + 1] ? range_of_slot(L.rslot[L.rstart[p + 1] - 1])
                                                : static_cast<int>((m - sys.awake_grains) % ranges);
    sp.gathered[c].push_back(p);
  }
  sp.gather_waits.assign(ranges, {});
  std::vector<char> reads(ranges);
  for (int c = 0; c < ranges; ++c) {
    std::fill(reads.begin(), reads.end(), 0);
    for (const auto p : sp.gathered[c])
      for (auto r = L.rstart[p]; r < L.rstart[p + 1]; ++r) reads[range_of_slot(L.rslot[r])] = 1;
    for (int r = 0; r < ranges; ++r)
      if (reads[r] && r != c) sp.gather_waits[c].push_back(r);
  }
  sp.first_need.assign(ranges + 1, 0);
  for (const auto& w : sp.waits)
    for (const auto& [r, need] : w) sp.first_need[r] = std::max(sp.first_need[r], need);
  sp.n_gathered = 0;
  for (const auto& g : sp.gathered) sp.n_gathered += static_cast<std::int64_t>(g.size());
}

void RangeSplit::integrate(System& s, StepWork& work) {
  const int threads = max_threads();
  const auto n_rows = static_cast<std::int64_t>(s.awake_grains), n_awake = static_cast<std::int64_t>(s.awake.size());
  if (threads == 1) {
    work.integrate(0, n_awake, 0);
    work.dormant(0, 1);
    return;
  }
  const int ranges = threads;  // one per thread, as in the force pass
  const bool current = version == s.list_version && n_ranges == ranges;
  if (!current) equal_cuts_ = equal_rows(n_rows, ranges);
  const std::int64_t* cuts = current ? rows.data() : equal_cuts_.data();
  Busy* timed = current ? busy.data() : nullptr;
  using Clock = std::chrono::steady_clock;
#pragma omp parallel
  {
    const Team in_team = this_team();
    const int team = in_team.size, me = in_team.me;
    for (int c = me; c < ranges; c += team) {
      const auto t0 = Clock::now();
      work.integrate(cuts[c], cuts[c + 1], me);
      if (c == 0) work.integrate(n_rows, n_awake, me);  // the wall
      if (timed) timed[c].seconds += std::chrono::duration<double>(Clock::now() - t0).count();
    }
    work.dormant(me, team);
  }
}

}  // namespace gj::dem
