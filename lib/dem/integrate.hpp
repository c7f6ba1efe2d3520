#pragma once
// The integrators (docs/MODEL.md, "Time integration"), applied to awake grains and wall
// particles, as named stages of a step:
//  ab2                 Adams-Bashforth 2: v(t+dt) = v + dt (3/2 a(t) - 1/2 a(t-dt)),
//                      x(t+dt) = x + dt (3/2 v(t) - 1/2 v(t-dt)), w likewise with the angular
//                      acceleration;
//  euler_start         AB2's first step, explicit Euler (no a(t-dt) yet);
//  verlet_first_half   velocity Verlet's first half: v' = v + dt/2 a(t); x += dt v' (then a(t+dt)
//  verlet_second_half  from (x, v')), and its second half-kick: v = v' + dt/2 a(t+dt).
// The stage is a template parameter of the loops (if constexpr), so each compiles to its own
// branch-free loop. IntegrationWork hands a step's integration to the force engine (StepWork).
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <vector>

#include <Eigen/Core>

#include "dem/engine.hpp"
#include "dem/step_scan.hpp"
#include "dem/system.hpp"

namespace gj::dem {

// The stages that integrate inside the force engine's loop (StepWork::integrate).
enum class Stage { ab2, euler_start, verlet_first_half };

// One integration stage of awake particles. Stage::ab2: runs of consecutive ones (ab2_run), then
// check() per particle. Otherwise particle m (an entry of System::awake) alone, update():
// Stage::euler_start or Stage::verlet_first_half. Simulation::step has swapped the buffers of AB2
// and Euler before: v, a, alpha point at v(t), a(t), alpha(t) (System::v_prev, a_prev,
// alpha_prev now) and v_prev, a_prev, alpha_prev at the storage that receives the new velocity
// and, zeroed once read, the next acceleration (System::v, a, alpha), which the force pass sums
// into. Sets `moved` when a particle is more than half the skin from its reference position;
// with Predict (AB2 and Euler), also `ahead`, from which step() bounds where the next AB2 step
// can put it. update() returns whether the particle was active (and, for Euler, is at the end of
// its step: post_step's scan follows). Plain pointers: a store through the char flags may alias
// anything, and would otherwise make the compiler reload every data pointer.
struct Integrate {
  double *x, *v, *a, *v_prev, *a_prev, *w, *alpha, *alpha_prev;
  const double* x_ref;
  const char* active;
  const std::int32_t* awake;
  double dt, limit;
  Eigen::Index n_grains;
  bool spin;
  // The next AB2 step moves each component by dt |3/2 v(t + dt) - 1/2 v(t)| <= dt speed, so no
  // particle gets farther from x_ref than sqrt(d2) + sqrt(3) dt speed.
  struct Ahead {
    double d2 = 0;     // the largest squared distance from x_ref now
    double speed = 0;  // the largest |3/2 v(t + dt) - 1/2 v(t)| of any component
  };
  template <Stage S, bool Predict>
  [[gnu::always_inline]] bool update(std::int64_t m, bool& moved, Ahead& ahead) const {
    static_assert(S != Stage::ab2, "AB2 steps go through ab2_run and check");
    constexpr bool euler = S == Stage::euler_start;
    const auto i = awake[m];
    if (!active[i]) return false;
    const std::int64_t o = 3 * static_cast<std::int64_t>(i);
    double d2 = 0;
    for (int c = 0; c < 3; ++c) {
      const double vc = v[o + c], ac = a[o + c];
      if constexpr (euler) {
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
      if constexpr (Predict && euler) ahead.speed = std::max(ahead.speed, std::fabs(1.5 * v_prev[o + c] - 0.5 * vc));
    }
    if (spin && i < n_grains)
      for (int c = 0; c < 3; ++c) {
        const double al = alpha[o + c];
        if constexpr (euler) w[o + c] += dt * al;
        if constexpr (!euler) w[o + c] += 0.5 * dt * al;
        (euler ? alpha_prev : alpha)[o + c] = 0;
      }
    if (d2 > limit) moved = true;
    if constexpr (Predict && euler) ahead.d2 = std::max(ahead.d2, d2);
    return euler;
  }
  // Stage::ab2 for `len` consecutive particles from index i, all active, all grains or all wall
  // particles, component by component over their contiguous storage (which the compiler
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

// A run of consecutive entries m .. m + len - 1 of System::awake that hold the consecutive
// particles i .. i + len - 1, all active and all grains or all wall particles: AB2 steps them
// over their contiguous storage at once (Integrate::ab2_run).
struct Run {
  std::int64_t m;
  std::int32_t i, len;
};

// The runs of the current pair list and active flags, remade only when either changed.
class Runs {
 public:
  // Remakes the runs for s if the list or the flags changed since they were made.
  void update(const System& s);
  [[nodiscard]] const std::vector<Run>& runs() const { return runs_; }
  // The active flags may have changed (a caller given the system to write).
  void flags_changed() { flags_changed_ = true; }
  // Grains `leaving` (ascending) become inactive: runs current until now lose them, which is
  // what update() would find anew, and stay current.
  void leave(const System& s, const std::vector<std::int32_t>& leaving);

 private:
  [[nodiscard]] bool current(const System& s) const { return version_ == s.list_version && !flags_changed_; }
  std::vector<Run> runs_;
  std::int64_t version_ = -1;  // the list they were made for
  bool flags_changed_ = true;
};

// A particle no step updates any more (scattered, dormant) must read the same in both buffers of
// each pair that Simulation::step swaps: its velocity in both, and no acceleration (a dormant
// grain has none; a scattered grain that is still listed until the next build gets zero from the
// force pass).
void freeze(System& s, Eigen::Index i);

// The integration of one step, for the force engine to call per range of particles (from inside
// its parallel region, or from RangeSplit::integrate). Each thread keeps its own findings;
// merged after.
class IntegrationWork final : public StepWork {
 public:
  IntegrationWork(const Integrate& in, const FrontScan& scan, Stage stage, bool predict, const std::vector<Run>& runs,
                  const DormantMove& dormant, int threads)
      : in_(in), scan_(scan), stage_(stage), predict_(predict), runs_(runs), dormant_(dormant.list),
        n_dormant_(dormant.n), dx_dormant_(dormant.dx), check_dormant_(dormant.check),
        per_(static_cast<std::size_t>(threads)) {}

  void integrate(std::int64_t m0, std::int64_t m1, int thread) override;
  // Bitwise what the integrator would do with v = v_prev = u0 and a = 0. Dormant grains can leave
  // too (a jet that misses the target, or flies sideways), but not before the crystal's exit time.
  void dormant(int thread, int team) override;
  // The merged findings: any particle beyond half the skin now, the bound on the next step
  // (Integrate::Ahead), the grains leaving, and whether a wake is due.
  void merge(bool& moved, Integrate::Ahead& ahead, Scan& found) const;

 private:
  struct alignas(64) Thread {
    bool moved = false, wake = false;
    Integrate::Ahead ahead;
    std::vector<std::int32_t> leaving;  // (allocates only when a grain leaves)
  };
  template <Stage S, bool Predict>
  void run(std::int64_t m0, std::int64_t m1, Thread& t);

  const Integrate in_;
  const FrontScan scan_;
  const Stage stage_;
  const bool predict_;
  const std::vector<Run>& runs_;
  const std::int32_t* dormant_;
  const std::int64_t n_dormant_;
  const Eigen::Vector3d dx_dormant_;
  const bool check_dormant_;
  std::vector<Thread> per_;
};

// Velocity Verlet's second half-kick, after the force pass: v += dt/2 a(t + dt) (w likewise) for
// the awake particles of the current list, with the end-of-step scan of each (found).
void verlet_second_half(System& s, double dt, const FrontScan& scan, Scan& found);

}  // namespace gj::dem
