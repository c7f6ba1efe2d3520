#pragma once
// The split of the awake grains' rows into one contiguous range per thread, for the
// several-thread force pass (pairs_parallel.hpp) and the step's integration, which takes the
// same ranges so that each thread integrates the particles whose rows it then computes. Made
// anew with each pair list, from the pair list alone (no contact law: compiled once,
// range_split.cpp):
// - the ranges: range c holds entries rows[c] .. rows[c+1] of System::awake, visited in
//   ascending order as with one thread; they are cut for equal time, each range's work being
//   timed (busy) and the next cuts placed by those times (dem/balance.hpp);
// - which particles are "direct": every pair in which the particle is the partner, and its own
//   row, lie in one range, so that the range's thread adds them in slot order. Most grains are
//   direct; the others (partners on both sides of a cut) and the wall are gathered, each by one
//   range;
// - what each range waits for: in the pair pass, the new state of the particles of other
//   ranges that its rows reach (the first grains above its cut, which their thread integrates
//   first, and the wall), and in the gather, the pair passes whose slots it reads.
// Where the cuts fall changes no result (the pass is bitwise the same for any split), only the
// speed.
#include <cstdint>
#include <vector>

#include "dem/system.hpp"

namespace gj::dem {

class StepWork;

// Seconds spent on a range, in a cache line of its own: each thread adds to its ranges' times
// several times a step, and a line shared by both would move between the cores each time.
struct alignas(64) Busy {
  double seconds = 0;
};

struct Wait {
  int range;          // the range whose integration it waits for (n_ranges: the wall)
  std::int64_t need;  // how many of its entries must be integrated (the wall: 1, all)
};

struct RangeSplit {
  std::int64_t version = -1;  // System::list_version it was made for
  int n_ranges = 0;
  std::vector<std::int64_t> rows;         // range c: entries rows[c] .. rows[c+1] of System::awake
  std::vector<std::int32_t> first;        // range c: the grains with indices in [first[c], first[c+1])
  std::vector<Busy> busy;                 // time spent on each range since the split
  std::vector<std::vector<Wait>> waits;   // per range: the most it needs of each other one
  std::vector<std::int64_t> first_need;   // per range: the most the others need of it
  std::vector<std::int32_t> slots;        // range c: slots slots[c] .. slots[c+1] (its rows')
  std::vector<char> direct;               // per particle (see above)
  // Per range, the awake particles that are not direct and are gathered by its thread: its own
  // grains, and the wall particles whose last pair is in its rows (so that the ranges before,
  // which it reads too, are usually done by then; a wall particle with no pairs goes to the
  // ranges in turn).
  std::vector<std::vector<std::int32_t>> gathered;
  // Per range, the other ranges whose pair passes its gather reads (the slots of its gathered
  // particles' reverse pairs): it waits for those only, not for every range.
  std::vector<std::vector<int>> gather_waits;
  std::int64_t n_gathered = 0;

  // Made for the list of sys in `ranges` ranges, unless it is already (the cuts then from the
  // last split's times, when it had as many ranges).
  void update(const System& sys, int ranges);
  // The step's integration alone, outside the force pass (a pair-list build may follow before
  // the forces): each thread of the team integrates the particles of its ranges in the force
  // pass (the wall with range 0), timed for the next cuts; ranges of equal rows when the split
  // is not that of the current list. (The force pass can also run the integration inside its
  // own region: ForceEngine::step_and_compute.)
  void integrate(System& s, StepWork& work);

 private:
  std::vector<std::int64_t> equal_cuts_;  // integrate()'s ranges when the split is not current
};

}  // namespace gj::dem
