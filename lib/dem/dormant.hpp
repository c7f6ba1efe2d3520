#pragma once
// The dormant crystal: the grains of the undisturbed incoming jet, moved rigidly and left out of
// the pair list and the force loop until the disturbance comes near (dormant.cpp explains the
// rule, why no contact is missed and why the default tolerance).
#include <cstdint>
#include <limits>
#include <vector>

#include <Eigen/Core>

#include "dem/params.hpp"
#include "dem/scatter.hpp"
#include "dem/system.hpp"

namespace gj::dem {

// Which grains are dormant, and the cut h_cut (at time t_cut) upstream of which they lie: what a
// checkpoint stores.
struct WakeState {
  std::vector<char> dormant;  // per grain
  double h_cut = 0, t_cut = 0;
};

// What the end-of-step scan needs of the crystal (FrontScan): whether any grain is left to wake,
// the disturbance threshold dv_max on a component of v - u, the height h_wake along `up` beyond
// which a disturbed particle calls for a wake, the crystal's velocity u and its upstream
// direction up.
struct WakeFront {
  bool on;
  double dv_max, h_wake;
  Eigen::Vector3d u, up;
};

// How a step moves the dormant grains (DormantCrystal::step, then StepWork::dormant): the first n
// of `list` by dx each (n = 0: the step is only counted), testing each for the zone when `check`.
struct DormantMove {
  const std::int32_t* list;
  std::int64_t n;
  Eigen::Vector3d dx;
  bool check;
};

class DormantCrystal {
 public:
  DormantCrystal(const DemParams::Resolved& p, Zone zone)
      : tol_(p.wake_tol), margin_(p.wake_margin), skin_(p.skin), zone_(zone) {}

  // At the start of a run (pair list and forces computed): puts to sleep the grains that move at
  // the crystal's velocity, touch nothing, feel no force and lie beyond the cut. Returns whether
  // any did (the pair list is then rebuilt without them).
  bool init(System& s);
  // The positions brought up to date: the lazy steps owed to the dormant grains are applied.
  void sync(System& s) {
    if (lazy_steps_ != 0) catch_up(s);
  }
  // This step's move of the dormant grains (ab2_step: a step of AB2 after its first; `time`: the
  // step's start). Far from the zone's edge (exit_time()) the move is only counted.
  DormantMove step(System& s, double dt, bool ab2_step, double time);
  // The scan's view of the crystal for a step that ends at t_next.
  [[nodiscard]] WakeFront front(double t_next) const;
  [[nodiscard]] bool can_wake() const { return on_ && !list_.empty(); }
  // A wake, in two halves around the pair-list build. release(): the cut moves to h_front +
  // wake_margin and every dormant grain below it wakes; returns the woken grains' flags (empty:
  // none woke). settle(): the woken and dormant grains move back along the jet until the overlap
  // of every woken grain with a particle awake before is down to `tolerated` (the new list's pairs).
  std::vector<char> release(System& s, double h_front);
  void settle(System& s, const std::vector<char>& woken, double tolerated);
  // The grains renumbered (Simulation's renumbering): grain i is grain new_of[i] now, and the
  // order of the dormant ones is kept.
  void renumber(const std::vector<std::int32_t>& new_of) {
    for (auto& i : list_) i = new_of[static_cast<std::size_t>(i)];
  }
  // Grains that scattered (inactive now) leave the crystal.
  void forget_scattered(const System& s);

  [[nodiscard]] WakeState state(const System& s) const { return {s.dormant, h_cut_, t_cut_}; }
  // Puts a checkpoint's crystal back, the velocities restored already (the crystal's is read off
  // its grains). Throws std::invalid_argument when dormant grains do not share one velocity.
  void restore(System& s, const WakeState& w);

  [[nodiscard]] double speed() const { return speed_; }
  [[nodiscard]] std::size_t size() const { return list_.size(); }
  [[nodiscard]] std::int64_t wakes() const { return wakes_; }
  [[nodiscard]] double last_overlap() const { return last_overlap_; }
  [[nodiscard]] double max_overlap() const { return max_overlap_; }
  [[nodiscard]] double last_shift() const { return last_shift_; }
  [[nodiscard]] double total_shift() const { return total_shift_; }

 private:
  [[nodiscard]] double exit_time(const System& s) const;
  void catch_up(System& s);

  double tol_, margin_, skin_;  // wake_tol, wake_margin, skin
  Zone zone_;
  bool on_ = false;
  Eigen::Vector3d u_ = Eigen::Vector3d::Zero();   // the crystal's velocity
  Eigen::Vector3d up_ = Eigen::Vector3d::Zero();  // upstream: -u / |u|
  double speed_ = 0;
  double h_cut_ = 0, t_cut_ = 0;
  std::vector<std::int32_t> list_;  // the dormant grains, ascending
  // Rigid steps of lazy_dx_ that the dormant grains' positions have not been given yet.
  std::int64_t lazy_steps_ = 0;
  Eigen::Vector3d lazy_dx_ = Eigen::Vector3d::Zero();
  double exit_ = -std::numeric_limits<double>::infinity();  // see exit_time()
  std::int64_t wakes_ = 0;
  double last_overlap_ = 0, max_overlap_ = 0, last_shift_ = 0, total_shift_ = 0;
};

}  // namespace gj::dem
