#pragma once
// One DEM run in memory: the system, its force engine, the integrator, neighbour-list upkeep,
// scattering and the guards. No I/O here (lib/run/demrun.cpp reads and writes the files), so
// tests drive it directly: two grains, a lattice, a jet.
//
// Integrators (docs/MODEL.md, "Time integration"), applied to grains in flight and wall particles:
//  ab2  v(t+dt) = v + dt (3/2 a(t) - 1/2 a(t-dt)),  x(t+dt) = x + dt (3/2 v(t) - 1/2 v(t-dt)),
//       w likewise with the angular acceleration; the first step is explicit Euler.
//  vv   velocity Verlet: v' = v + dt/2 a(t); x += dt v'; a(t+dt) from (x, v'); v = v' + dt/2 a.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/particles.hpp"
#include "core/wall.hpp"
#include "dem/engine.hpp"
#include "dem/laws.hpp"
#include "dem/params.hpp"
#include "dem/system.hpp"
#include "dem/team_choice.hpp"

namespace gj::dem {

// The interaction zone (docs/MODEL.md, "Scattering"): a grain scatters when its distance from the
// axis exceeds `radius` or its centre falls below `z_min`.
struct Zone {
  double radius = std::numeric_limits<double>::infinity();
  double z_min = -std::numeric_limits<double>::infinity();
};

struct ScatterRecord {
  std::int64_t id;
  double time;
  Eigen::Vector3d position, velocity;
};

// A run stopped by a guard (overlap above the limit, NaN); the message names step and particles.
struct GuardError : std::runtime_error {
  using std::runtime_error::runtime_error;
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
  void run_until(double t_end);  // steps while time < t_end - dt/2 and grains are in flight

  // The state. The dormant grains' positions are brought up to date first (they move only when
  // read: sync_dormant), so what a caller sees is exactly what stepping them would have given;
  // hence system() is not free: loops that only need the clock use steps() and time().
  [[nodiscard]] const System& system() const {
    const_cast<Simulation*>(this)->sync_dormant();  // (logically const: the values are the same)
    return s_;
  }
  [[nodiscard]] System& system() {
    sync_dormant();
    ++active_changes_;  // (the caller may change the active flags: runs_ is remade)
    return s_;
  }
  [[nodiscard]] std::int64_t steps() const { return s_.step; }
  [[nodiscard]] double time() const { return s_.time; }
  [[nodiscard]] const DemParams::Resolved& params() const { return p_; }
  [[nodiscard]] Eigen::Index in_flight() const { return in_flight_; }

  // Scattering records since the last call, in order of time then grain index.
  std::vector<ScatterRecord> take_scattered();

  // Kinetic energy of the grains in flight (translation + rotation), and of the wall.
  [[nodiscard]] double grain_kinetic_energy() const;
  [[nodiscard]] double wall_kinetic_energy() const;
  [[nodiscard]] Eigen::Vector3d grain_momentum() const;
  [[nodiscard]] std::int64_t list_builds() const { return builds_; }
  // Steps whose integration ran inside the force pass (several threads, AB2: step()).
  [[nodiscard]] std::int64_t fused_steps() const { return fused_steps_; }
  // Steps that ran on one thread of several because their pair list was short (step()).
  [[nodiscard]] std::int64_t unshared_steps() const { return unshared_steps_; }

  // After a resume: rebuilds the pair list from the restored state and puts back the springs of
  // the pairs in contact (the accelerations are restored by the caller, not recomputed). The
  // pairs (i < j) come sorted by (i, j), history_size() springs each.
  void restore(const std::vector<std::array<std::int32_t, 2>>& pairs, const std::vector<double>& springs);

  // The dormant crystal (simulation.cpp explains it): which grains are dormant, and the cut
  // h_cut (at time t_cut) upstream of which they lie. A checkpoint stores it; a resume puts it
  // back after the velocities (the crystal's velocity is read off its grains) and before
  // restore(). Throws std::invalid_argument when dormant grains do not share one velocity.
  struct WakeState {
    std::vector<char> dormant;  // per grain
    double h_cut = 0, t_cut = 0;
  };
  [[nodiscard]] WakeState wake_state() const;
  void restore_wake(const WakeState& w);
  [[nodiscard]] Eigen::Index dormant_count() const { return static_cast<Eigen::Index>(dormant_list_.size()); }
  [[nodiscard]] std::int64_t wakes() const { return wakes_; }
  // The largest overlap between a grain woken by the last wake (by any wake of this process)
  // and a particle that was awake (the contact left out while it slept), and how far the last
  // wake (all wakes of this process) moved the woken and dormant grains back along the jet to
  // take such overlaps back to what the tolerance allows (simulation.cpp, wake()). Not kept in
  // checkpoints: a resumed run counts its own wakes.
  [[nodiscard]] double last_wake_overlap() const { return last_wake_overlap_; }
  [[nodiscard]] double max_wake_overlap() const { return max_wake_overlap_; }
  [[nodiscard]] double last_wake_shift() const { return last_wake_shift_; }
  [[nodiscard]] double wake_shift() const { return wake_shift_; }
  // The springs of the pairs in contact, for a checkpoint.
  void contact_history(std::vector<std::array<std::int32_t, 2>>& pairs, std::vector<double>& springs) const;

 private:
  // At a build: the contact state of the last list's pairs into the slots of the new one
  // (map: slot_map from the last list to the new one).
  void carry_contacts(const std::vector<std::int32_t>& map);
  void rebuild_list();
  void compute_forces();
  void init_wake();
  // The overlap a wake may leave between a woken grain and one awake before: released, it gives
  // the pair a relative velocity of wake_tol |u0| (undamped, reduced mass m/2: the law says).
  [[nodiscard]] double wake_overlap() const { return law_->overlap_for_speed(p_.wake_tol * speed_); }
  void wake(double h_front);
  [[nodiscard]] double dormant_exit_time() const;
  // What the end of a step found: the grains leaving the zone (awake or dormant, in no particular
  // order), and whether the front has come near enough to the cut for a wake.
  struct Scan {
    std::vector<std::int32_t> leaving;
    bool wake = false;
  };
  // One integration step of awake particles. Mode 0, AB2: runs of consecutive ones (ab2_run),
  // then check() per particle. Otherwise particle m (an entry of System::moving) alone,
  // update(): mode 1, AB2's first step (explicit Euler); 2, the first half of velocity Verlet.
  // step() has swapped the buffers of AB2 and Euler before: v, a, alpha point at v(t), a(t),
  // alpha(t) (System::v_prev, a_prev, alpha_prev now) and v_prev, a_prev, alpha_prev at the
  // storage that receives the new velocity and, zeroed once read, the next acceleration
  // (System::v, a, alpha), which the force pass sums into. Sets `moved` when a particle is more
  // than half the skin from its reference position; with Predict (AB2 and Euler), also `ahead`,
  // from which step() bounds where the next AB2 step can put it. update() returns whether the
  // particle was active (and, for Euler, is at the end of its step: post_step's scan follows).
  struct Integrate {
    double *x, *v, *a, *v_prev, *a_prev, *w, *alpha, *alpha_prev;
    const double* x_ref;
    const char* active;
    const std::int32_t* moving;
    double dt, limit;
    Eigen::Index n_grains;
    bool spin;
    // The next AB2 step moves each component by dt |3/2 v(t + dt) - 1/2 v(t)| <= dt speed, so no
    // particle gets farther from x_ref than sqrt(d2) + sqrt(3) dt speed.
    struct Ahead {
      double d2 = 0;     // the largest squared distance from x_ref now
      double speed = 0;  // the largest |3/2 v(t + dt) - 1/2 v(t)| of any component
    };
    template <int Mode, bool Predict>
    [[gnu::always_inline]] bool update(std::int64_t m, bool& moved, Ahead& ahead) const {
      const auto i = moving[m];
      if (!active[i]) return false;
      const std::int64_t o = 3 * static_cast<std::int64_t>(i);
      double d2 = 0;
      for (int c = 0; c < 3; ++c) {
        const double vc = v[o + c], ac = a[o + c];
        static_assert(Mode == 1 || Mode == 2, "AB2 steps go through ab2_run and check");
        if constexpr (Mode == 1) {
          x[o + c] += dt * vc;
          v_prev[o + c] = vc + dt * ac;
          a_prev[o + c] = 0;
        } else {
          v[o + c] = vc + 0.5 * dt * ac;
          x[o + c] += dt * v[o + c];
          a[o + c] = 0;
        }
        const double dx = x[o + c] - x_ref[o + c];
        d2 += dx * dx;
        if constexpr (Predict && Mode != 2) ahead.speed = std::max(ahead.speed, std::fabs(1.5 * v_prev[o + c] - 0.5 * vc));
      }
      if (spin && i < n_grains)
        for (int c = 0; c < 3; ++c) {
          const double al = alpha[o + c];
          if constexpr (Mode == 1) w[o + c] += dt * al;
          if constexpr (Mode == 2) w[o + c] += 0.5 * dt * al;
          (Mode == 2 ? alpha : alpha_prev)[o + c] = 0;
        }
      if (d2 > limit) moved = true;
      if constexpr (Predict && Mode != 2) ahead.d2 = std::max(ahead.d2, d2);
      return Mode != 2;
    }
    // AB2 (mode 0) for `len` consecutive particles from index i, all active, all grains or all
    // wall particles, component by component over their contiguous storage (which the compiler
    // vectorises): x += dt (3/2 v - 1/2 v_prev), v_new = v + dt (3/2 a - 1/2 a_prev), the next
    // acceleration's storage zeroed; check() then does the rest per particle.
    template <bool Predict>
    void ab2_run(std::int64_t i, std::int64_t len, Ahead& ahead) const {
      const std::int64_t o = 3 * i, n = 3 * len;
      double* __restrict xs = x + o;
      const double* __restrict vs = v + o;
      const double* __restrict as = a + o;
      double* __restrict vn = v_prev + o;  // v(t - dt) in, v(t + dt) out
      double* __restrict an = a_prev + o;  // a(t - dt) in, zero out
      const double h = dt;
      double speed = ahead.speed;
      // (The max is exact in any order, and without the reduction clause GCC would not vectorise
      // the loop with it: the prediction's loop then ran at scalar speed.)
#pragma omp simd reduction(max : speed)
      for (std::int64_t k = 0; k < n; ++k) {
        const double vc = vs[k], ac = as[k];
        xs[k] += h * (1.5 * vc - 0.5 * vn[k]);
        const double v_new = vc + h * (1.5 * ac - 0.5 * an[k]);
        vn[k] = v_new;
        an[k] = 0;
        if constexpr (Predict) speed = std::max(speed, std::fabs(1.5 * v_new - 0.5 * vc));
      }
      ahead.speed = speed;
      if (spin && i < n_grains) {
        double* __restrict ws = w + o;
        const double* __restrict al = alpha + o;
        double* __restrict aln = alpha_prev + o;
        for (std::int64_t k = 0; k < n; ++k) {
          ws[k] += h * (1.5 * al[k] - 0.5 * aln[k]);
          aln[k] = 0;
        }
      }
    }
    // After ab2_run: particle i's distance from its reference position, as update() finds it.
    template <bool Predict>
    [[gnu::always_inline]] void check(std::int64_t i, bool& moved, Ahead& ahead) const {
      const std::int64_t o = 3 * i;
      double d2 = 0;
      for (int c = 0; c < 3; ++c) {
        const double dx = x[o + c] - x_ref[o + c];
        d2 += dx * dx;
      }
      if (d2 > limit) moved = true;
      if constexpr (Predict) ahead.d2 = std::max(ahead.d2, d2);
    }
  };
  // The scan itself, per awake particle i (entry m of System::moving) at the end of a step:
  // whether it leaves the zone, and whether it is a disturbed particle (a wall particle, or a grain
  // off the crystal's velocity by more than wake_tol) beyond h_wake, the height at which the
  // front calls for a wake at the end of this step. Only particles that near the cut are tested
  // for disturbance; the front itself is found again, exactly, only when a wake is due
  // (post_step). `v` is where the step's new velocities are (AB2: still in v_prev's storage).
  struct FrontScan {
    FrontScan(const Simulation& sim, const double* velocities, double t_next);
    const double* x;
    const double* v;
    double r2, z_min;
    bool front;
    double dv_max, h_wake;
    Eigen::Vector3d u, up;
    std::int64_t moving_grains;
    [[nodiscard]] bool leaves(Eigen::Index i) const {
      const double px = x[3 * i], py = x[3 * i + 1];
      return px * px + py * py > r2 || x[3 * i + 2] < z_min;
    }
    [[nodiscard]] double height(Eigen::Index i) const { return up.dot(Eigen::Map<const Eigen::Vector3d>(x + 3 * i)); }
    [[nodiscard]] bool disturbed(std::int64_t m, Eigen::Index i) const {
      return m >= moving_grains || (Eigen::Map<const Eigen::Vector3d>(v + 3 * i) - u).cwiseAbs().maxCoeff() > dv_max;
    }
    [[gnu::always_inline]] void operator()(std::int64_t m, Eigen::Index i, std::vector<std::int32_t>& leaving,
                                           bool& wake) const {
      if (m < moving_grains && leaves(i)) leaving.push_back(static_cast<std::int32_t>(i));
      if (front && height(i) > h_wake && disturbed(m, i)) wake = true;
    }
  };
  class Work;  // one step's integration for the force engine (simulation.cpp)
  // A run of consecutive entries m .. m + len - 1 of System::moving that hold the consecutive
  // particles i .. i + len - 1, all active and all grains or all wall particles: AB2 steps them
  // over their contiguous storage at once (Integrate::ab2_run).
  struct Run {
    std::int64_t m;
    std::int32_t i, len;
  };
  // runs_ for the current list and active flags (remade after a build or a change of the flags).
  void update_runs();
  void split_runs(const std::vector<std::int32_t>& leaving);
  void post_step(Scan& scan);
  // Moves the dormant grains by the lazy_steps_ rigid steps of lazy_dx_ owed to them, bitwise as
  // that many steps would (gj::repeat_add), and clears the debt.
  void sync_dormant();  // scattering, then any wake the front calls for
  void scatter(std::vector<std::int32_t>& leaving);
  void freeze(Eigen::Index i);
  void check_guards() const;

  DemParams::Resolved p_;
  Zone zone_;
  double overlap_limit_;
  System s_;
  std::unique_ptr<ContactModel> law_;  // what the run asks of its contact law (laws.hpp)
  std::unique_ptr<ForceEngine> engine_;
  std::vector<ScatterRecord> scattered_;
  // Times the active flags may have changed (a scattering, or a caller given the system to write).
  std::int64_t active_changes_ = 0;
  std::vector<Run> runs_;
  std::int64_t runs_version_ = -1, runs_active_changes_ = -1;  // what runs_ was made for
  Eigen::Index in_flight_ = 0;
  std::int64_t builds_ = 0;
  // The current list will still hold after the next step's integration (the last step predicted
  // it): that step may integrate inside the force pass (step()).
  bool list_holds_ = false;
  std::int64_t fused_steps_ = 0;
  std::size_t min_pairs_per_thread_ = kMinPairsPerThread;
  std::int64_t unshared_steps_ = 0;  // steps on one thread of several (min_pairs_per_thread_)
  TeamChoice team_choice_;
  // The dormant crystal.
  bool wake_on_ = false;
  Eigen::Vector3d u_rigid_ = Eigen::Vector3d::Zero();   // the crystal's velocity
  Eigen::Vector3d upstream_ = Eigen::Vector3d::Zero();  // -u_rigid / |u_rigid|
  double speed_ = 0;
  double h_cut_ = 0, t_cut_ = 0;
  std::vector<std::int32_t> dormant_list_;  // ascending
  // Rigid steps of lazy_dx_ that the dormant grains' positions have not been given yet.
  std::int64_t lazy_steps_ = 0;
  Eigen::Vector3d lazy_dx_ = Eigen::Vector3d::Zero();
  double dormant_exit_ = -std::numeric_limits<double>::infinity();  // see dormant_exit_time()
  std::int64_t wakes_ = 0;
  double last_wake_overlap_ = 0, max_wake_overlap_ = 0, last_wake_shift_ = 0, wake_shift_ = 0;
};

}  // namespace gj::dem
