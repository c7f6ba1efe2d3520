#pragma once
// One DEM run in memory: the system, its force engine and the step that joins the parts, each in
// its own file: the integrators (dem/integrate.hpp), the dormant crystal (dem/dormant.hpp),
// scattering (dem/scatter.hpp) and the end-of-step scan that feeds both (dem/step_scan.hpp).
// simulation.cpp holds the step, the pair-list upkeep and the guards; simulation_state.cpp what
// callers read and restore (energies, checkpoint state). No I/O here (lib/run/demrun.cpp reads
// and writes the files), so tests drive it directly: two grains, a lattice, a jet.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/particles.hpp"
#include "core/threads.hpp"
#include "core/wall.hpp"
#include "dem/dormant.hpp"
#include "dem/engine.hpp"
#include "dem/integrate.hpp"
#include "dem/laws.hpp"
#include "dem/params.hpp"
#include "dem/scatter.hpp"
#include "dem/step_scan.hpp"
#include "dem/system.hpp"
#include "dem/team_choice.hpp"

namespace gj::dem {

// A run stopped by a guard (overlap above the limit, NaN); the message names step and particles.
struct GuardError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// The wall time of each part of the steps, summed over this process's steps (step()), in
// seconds: where a run's time goes (demrun's closing summary).
struct StepTimes {
  double forces = 0;       // the force pass; on several threads the integration inside it too
  double integration = 0;  // the integration outside the force pass, the dormant crystal's move
  double builds = 0;       // pair-list builds, wherever they fall
  double scattering = 0;   // scattering and wakes, less their builds
  double other = 0;        // the rest of step(): its set-up, the guards
  [[nodiscard]] double total() const { return forces + integration + builds + scattering + other; }
};

class Simulation {
 public:
  Simulation(const DemParams::Resolved& params, const ParticleSet& grains,
             const std::optional<Wall>& wall, Zone zone, double overlap_limit = 0.2);

  void step();
  // A step shares its work among the threads only when each gets at least this many listed pairs;
  // below, one thread is faster (the standard scene's tail: docs/PERFORMANCE.md). Either way the
  // results are bitwise the same; tests set 0 to take the several-thread path at any size.
  static constexpr std::size_t kMinPairsPerThread = 5000;
  void set_min_pairs_per_thread(std::size_t pairs) { min_pairs_per_thread_ = pairs; }
  // Whether such a step always runs on the team (the default) or on whichever of the team and
  // one thread the run measures faster (team_choice.hpp; demrun's --thread-policy adaptive).
  void set_team_choice(const TeamChoice& choice) { team_choice_ = choice; }
  [[nodiscard]] const TeamChoice& team_choice() const { return team_choice_; }
  // The threads for work on the state between steps (bringing the dormant grains up to date, a
  // frame's copy and virial): the team while the steps run on it, one thread while the team
  // choice has found one faster. With a core busy elsewhere, a region on the team there would
  // wait for that core's turn (docs/PERFORMANCE.md, "A busy machine").
  [[nodiscard]] int threads_between_steps() const { return team_choice_.team() ? max_threads() : 1; }
  void run_until(double t_end);  // steps while time < t_end - dt/2 and grains are in flight
  // Every `builds` pair-list builds (0: never, the default), the grains are renumbered so that
  // those scattered come before those in flight, each in its order (System::input_index). The
  // results are bitwise the same; the steps run faster, since the awake grains then lie together
  // in memory (docs/PERFORMANCE.md, "The awake grains together"). demrun renumbers every
  // kRenumberEvery builds.
  static constexpr std::int64_t kRenumberEvery = 3;
  void set_renumbering(std::int64_t builds) { renumber_every_ = builds; }
  // Whether the passes keep each contact's force and torque for the contact virial (System::
  // pair_records; on by default). Off, a run on one thread skips two stores per contact, with
  // bitwise the same trajectory, and grain_virial() refuses the state. Set before the first step.
  void set_pair_records(bool on) { s_.pair_records = on; }

  // The state. The dormant grains' positions are brought up to date first (they move only when
  // read: DormantCrystal::sync), so what a caller sees is exactly what stepping them would have
  // given; hence system() is not free: loops that only need the clock use steps() and time().
  [[nodiscard]] const System& system() const {
    const_cast<Simulation*>(this)->sync_dormant();  // (logically const: the values are the same)
    return s_;
  }
  [[nodiscard]] System& system() {
    sync_dormant();
    runs_.flags_changed();  // (the caller may change the active flags: the runs are remade)
    return s_;
  }
  [[nodiscard]] std::int64_t steps() const { return s_.step; }
  [[nodiscard]] double time() const { return s_.time; }
  [[nodiscard]] const DemParams::Resolved& params() const { return p_; }
  [[nodiscard]] Eigen::Index in_flight() const { return scattering_.in_flight(); }

  // Scattering records since the last call, in order of time then grain index.
  std::vector<ScatterRecord> take_scattered() { return scattering_.take(); }

  // Kinetic energy of the grains in flight (translation + rotation), and of the wall.
  [[nodiscard]] double grain_kinetic_energy() const;
  [[nodiscard]] double wall_kinetic_energy() const;
  [[nodiscard]] Eigen::Vector3d grain_momentum() const;
  [[nodiscard]] std::int64_t list_builds() const { return builds_; }
  // The pairs in the current list, and the pairs in contact summed over this process's builds
  // (each build's count: those a build carries into its new list).
  [[nodiscard]] std::size_t listed_pairs() const { return s_.list.size(); }
  [[nodiscard]] std::int64_t contacts_at_builds() const { return contacts_at_builds_; }
  // Steps whose integration ran inside the force pass (several threads, AB2: step()).
  [[nodiscard]] std::int64_t fused_steps() const { return fused_steps_; }
  // Steps that ran on one thread of several because their pair list was short (step()).
  [[nodiscard]] std::int64_t unshared_steps() const { return unshared_steps_; }
  [[nodiscard]] const StepTimes& step_times() const { return times_; }

  // After a resume: rebuilds the pair list from the restored state and puts back the springs of
  // the pairs in contact (the accelerations are restored by the caller, not recomputed). The
  // pairs (i < j) come sorted by (i, j), history_size() springs each.
  void restore(const std::vector<std::array<std::int32_t, 2>>& pairs, const std::vector<double>& springs);

  // The dormant crystal (dem/dormant.cpp explains it): which grains are dormant, and the cut
  // h_cut (at time t_cut) upstream of which they lie. A checkpoint stores it; a resume puts it
  // back after the velocities (the crystal's velocity is read off its grains) and before
  // restore(). Throws std::invalid_argument when dormant grains do not share one velocity.
  using WakeState = dem::WakeState;
  [[nodiscard]] WakeState wake_state() const { return dormant_.state(s_); }
  void restore_wake(const WakeState& w) { dormant_.restore(s_, w); }
  [[nodiscard]] Eigen::Index dormant_count() const { return static_cast<Eigen::Index>(dormant_.size()); }
  [[nodiscard]] std::int64_t wakes() const { return dormant_.wakes(); }
  // The largest overlap between a grain woken by the last wake (by any wake of this process)
  // and a particle that was awake (the contact left out while it slept), and how far the last
  // wake (all wakes of this process) moved the woken and dormant grains back along the jet to
  // take such overlaps back to what the tolerance allows (DormantCrystal::settle). Not kept in
  // checkpoints: a resumed run counts its own wakes.
  [[nodiscard]] double last_wake_overlap() const { return dormant_.last_overlap(); }
  [[nodiscard]] double max_wake_overlap() const { return dormant_.max_overlap(); }
  [[nodiscard]] double last_wake_shift() const { return dormant_.last_shift(); }
  [[nodiscard]] double wake_shift() const { return dormant_.total_shift(); }
  // The springs of the pairs in contact, for a checkpoint.
  void contact_history(std::vector<std::array<std::int32_t, 2>>& pairs, std::vector<double>& springs) const;

 private:
  // The stages of step() (simulation.cpp).
  // At a build: the contact state of the last list's pairs in contact into their slots of the
  // new list.
  void carry_contacts(const PairList& next);
  void rebuild_list();
  void compute_forces();
  [[nodiscard]] Integrate integration(bool ab2, double limit);
  // The end-of-step scan for velocities `v` and a step that ends at t_next.
  [[nodiscard]] FrontScan scan_at(const double* v, double t_next) const {
    return {s_, scattering_.zone(), dormant_.front(t_next), v};
  }
  void post_step(Scan& scan);  // scattering, then any wake the front calls for
  void scatter(std::vector<std::int32_t>& leaving);
  void wake(double h_front);
  // The overlap a wake may leave between a woken grain and one awake before: released, it gives
  // the pair a relative velocity of wake_tol |u0| (undamped, reduced mass m/2: the law says).
  [[nodiscard]] double wake_overlap() const { return law_->overlap_for_speed(p_.wake_tol * dormant_.speed()); }
  void sync_dormant() {
    const ThreadLimit limit(threads_between_steps());
    dormant_.sync(s_);
  }
  void check_guards() const;
  void renumber(Scan& found);  // the scattered grains before the others (simulation.cpp)

  DemParams::Resolved p_;
  double overlap_limit_;
  System s_;
  std::unique_ptr<ContactModel> law_;  // what the run asks of its contact law (laws.hpp)
  std::unique_ptr<ForceEngine> engine_;
  Scattering scattering_;
  DormantCrystal dormant_;
  Runs runs_;  // AB2's runs of consecutive awake particles
  std::int64_t builds_ = 0;
  std::int64_t contacts_at_builds_ = 0;
  // The current list will still hold after the next step's integration (the last step predicted
  // it): that step may integrate inside the force pass (step()).
  bool list_holds_ = false;
  std::int64_t fused_steps_ = 0;
  std::size_t min_pairs_per_thread_ = kMinPairsPerThread;
  std::int64_t unshared_steps_ = 0;  // steps on one thread of several (min_pairs_per_thread_)
  TeamChoice team_choice_;
  StepTimes times_;
  std::int64_t renumber_every_ = 0;  // builds between renumberings; 0: never
  std::vector<std::int32_t> renumbered_from_, renumbered_to_;  // the last renumbering's maps, until its build
};

}  // namespace gj::dem
