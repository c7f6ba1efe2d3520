#include "dem/simulation.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "core/error.hpp"
#include "core/repeat_add.hpp"
#include "core/threads.hpp"

#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace gj::dem {

Simulation::Simulation(const DemParams::Resolved& params, const ParticleSet& grains,
                       const std::optional<WallInput>& wall, Zone zone, double overlap_limit)
    : p_(params), zone_(zone), overlap_limit_(overlap_limit), law_(contact_model(params)), engine_(law_->engine(params)) {
  const Eigen::Index ng = grains.size(), nw = wall ? wall->position.cols() : 0, n = ng + nw;
  s_.n_grains = ng;
  s_.n_wall = nw;
  s_.x.resize(3, n);
  s_.v.resize(3, n);
  s_.x.leftCols(ng) = grains.position;
  s_.v.leftCols(ng) = grains.velocity;
  if (wall) {
    s_.x.rightCols(nw) = wall->position;
    s_.v.rightCols(nw) = wall->velocity;
    s_.wall.anchor = wall->anchor;
    for (std::size_t k = 0; k < wall->links.size(); ++k)
      s_.wall.links.push_back({static_cast<std::int32_t>(wall->links[k][0]), static_cast<std::int32_t>(wall->links[k][1])});
    s_.wall.rest = wall->rest;
  } else {
    s_.wall.anchor.resize(3, 0);
  }
  s_.wall.index();
  s_.a.setZero(3, n);
  s_.a_prev.setZero(3, n);
  s_.v_prev.setZero(3, n);
  s_.has_spin = engine_->needs_spin();
  if (s_.has_spin) {
    s_.w.setZero(3, n);
    if (grains.angular_velocity) s_.w.leftCols(ng) = *grains.angular_velocity;
    s_.alpha.setZero(3, n);
    s_.alpha_prev.setZero(3, n);
  }
  s_.active.assign(n, 1);
  s_.state.assign(ng, 0);
  s_.dormant.assign(ng, 0);
  in_flight_ = ng;
  rebuild_list();
  compute_forces();
  init_wake();
}

// --- The dormant crystal -------------------------------------------------------------------------
// The jet (docs/MODEL.md) starts as a crystal whose grains all move at u0 and do not touch. Until a
// disturbance reaches them they move rigidly: no contact force, no change of velocity. The
// disturbance from the impact runs up the crystal as sound and decays there exponentially
// (docs/PERFORMANCE.md, "The dormant crystal", has it measured). Such grains are "dormant": they
// leave the pair list and the force loop and are moved by x += dt u0 (what the integrators give
// them bitwise: a = 0, v = v_prev = u0). Those steps are only counted, and applied when the
// positions are read (system(), a wake, the exit test near dormant_exit_): repeat_add gives k
// additions at once, bitwise the loop.
//
// Along the upstream direction h = x . (-u0/|u0|), dormant grains all lie beyond a cut h_cut,
// which moves with them. Each step the front h_F is the largest h of an awake particle that is
// disturbed: a wall particle, or a grain whose velocity differs from u0 by more than wake_tol
// |u0| in some component. When the front comes within wake_margin / 2 of the cut, every dormant
// grain below h_F + wake_margin wakes (with v_prev = u0, a_prev = 0, as if it had been computed
// all along) and the pair list is rebuilt. A disturbance advances by less than a grain diameter
// per step (a contact needs a distance below d), so a disturbed grain never comes within d of a
// dormant one. What this leaves out: the contact forces between the awake crystal ahead of the
// front and the dormant grains, which come only from disturbances below wake_tol. Over the time
// the cut waits, though, the awake grains below it (slower by up to wake_tol) are run into by
// the rigid crystal: the overlap grows, and released at once it would be a pulse far above
// wake_tol. So a wake moves the woken and the dormant grains back along the jet, rigidly, until
// every overlap of a woken grain with the grains awake before is down to what wake_tol allows
// (wake()). wake_tol = 0 turns it all off; gravity (a != 0) and grains that touch or move at
// other velocities never sleep.
//
// The default wake_tol = 1e-4 leaves out velocity deviations below 1e-4 u0 in the incoming
// crystal (kinetic energy below 1e-8 of the jet's, temperatures below 1e-8 u0^2 where the flow
// near the target has 1e-2): the largest tolerance whose observables near the target stay within
// the chaos between runs that differ in round-off only (docs/PERFORMANCE.md, "The dormant
// crystal", has the measurements).

void Simulation::init_wake() {
  const Eigen::Index ng = s_.n_grains;
  if (p_.wake_tol <= 0 || ng == 0) return;
  u_rigid_ = s_.v.col(0);
  speed_ = u_rigid_.norm();
  if (!(speed_ > 0)) return;
  upstream_ = -u_rigid_ / speed_;
  wake_on_ = true;
  // Grains that touch something, feel a force, spin or move otherwise are awake from the start
  // and, like the wall, define the first front.
  std::vector<char> eligible(ng, 1);
  const auto& L = s_.list;
  for (Eigen::Index i = 0; i < ng; ++i)
    for (auto k = L.start[i]; k < L.start[i + 1]; ++k)
      if (s_.touching[k]) {
        eligible[i] = 0;
        if (L.partner[k] < ng) eligible[L.partner[k]] = 0;
      }
  double h_front = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < s_.size(); ++i) {
    bool ok = i < ng && eligible[i] && s_.v.col(i) == u_rigid_ && s_.a.col(i).isZero(0);
    if (ok && s_.has_spin) ok = s_.w.col(i).isZero(0);
    if (i < ng) eligible[i] = ok;
    if (!ok) h_front = std::max(h_front, upstream_.dot(s_.x.col(i)));
  }
  h_cut_ = h_front + p_.wake_margin;
  t_cut_ = s_.time;
  for (Eigen::Index i = 0; i < ng; ++i)
    if (eligible[i] && upstream_.dot(s_.x.col(i)) > h_cut_) {
      s_.dormant[i] = 1;
      dormant_list_.push_back(static_cast<std::int32_t>(i));
      freeze(i);  // v = v_prev = u0, a = a_prev = 0
    }
  dormant_exit_ = dormant_exit_time();
  if (!dormant_list_.empty()) rebuild_list();
}

// The earliest time a dormant grain, moving on at u0, would leave the zone (infinity: never).
// Wakes and scattering only remove dormant grains, so the value stays a safe lower bound; each
// wake computes it anew (later: the lowest dormant grains have woken).
double Simulation::dormant_exit_time() const {
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d& u = u_rigid_;
  const double R2 = zone_.radius * zone_.radius, a = u.x() * u.x() + u.y() * u.y();
  double first = inf;
  for (const auto i : dormant_list_) {
    const Eigen::Vector3d p = s_.x.col(i);
    double t = inf;
    if (u.z() < 0 && std::isfinite(zone_.z_min)) t = std::max(0.0, (p.z() - zone_.z_min) / -u.z());
    if (std::isfinite(R2)) {
      const double c = p.x() * p.x() + p.y() * p.y() - R2;
      if (c > 0) {
        t = 0;  // outside already
      } else if (a > 0) {  // the later root of |p + u t|^2 = R^2 (the disc is left there)
        const double b = 2 * (p.x() * u.x() + p.y() * u.y());
        t = std::min(t, std::max(0.0, (-b + std::sqrt(b * b - 4 * a * c)) / (2 * a)));
      }
    }
    first = std::min(first, t);
  }
  return s_.time + first;
}

void Simulation::sync_dormant() {
  if (lazy_steps_ == 0) return;
  const auto n = static_cast<std::int64_t>(dormant_list_.size());
  const std::int64_t k = lazy_steps_;
  const Eigen::Vector3d dx = lazy_dx_;
  double* x = s_.x.data();
  const std::int32_t* dormant = dormant_list_.data();
#pragma omp parallel for schedule(static) if (n > 4096)
  for (std::int64_t m = 0; m < n; ++m)
    for (int c = 0; c < 3; ++c) {
      double& xc = x[3 * static_cast<std::int64_t>(dormant[m]) + c];
      xc = repeat_add(xc, dx[c], k);
    }
  lazy_steps_ = 0;
}

void Simulation::wake(double h_front) {
  sync_dormant();
  h_cut_ = h_front + p_.wake_margin;
  t_cut_ = s_.time;
  std::size_t kept = 0;
  std::vector<char> woken(s_.n_grains, 0);
  for (const auto i : dormant_list_) {
    if (upstream_.dot(s_.x.col(i)) > h_cut_) {
      dormant_list_[kept++] = i;
      continue;
    }
    woken[i] = 1;
    s_.dormant[i] = 0;
    s_.v_prev.col(i) = u_rigid_;
    s_.a_prev.col(i).setZero();
    s_.a.col(i).setZero();
  }
  if (kept == dormant_list_.size()) return;
  dormant_list_.resize(kept);
  dormant_exit_ = dormant_exit_time();  // (later now: the lowest dormant grains have woken)
  ++wakes_;
  rebuild_list();
  // The crystal was moved rigidly, the awake grains below the cut a little slower (by up to
  // wake_tol): the dormant crystal has run into them, and the grains woken now overlap those
  // awake before. Released, the overlap would send a pulse of about the speed it stores (for
  // Hooke's law overlap x sqrt(2 k_n / m))
  // up the crystal, far above the tolerance, which wakes the crystal ahead at once and leaves it
  // looser than computed (docs/PERFORMANCE.md, "The dormant crystal"). So
  // the woken and the dormant grains move back along the jet, rigidly, by the least distance
  // that brings every such overlap down to what the tolerance allows, wake_overlap(): released,
  // that gives a pair a relative velocity of at most wake_tol |u0|. (The move stands for the
  // compression the crystal ahead would have taken up.)
  const auto& L = s_.list;
  const Eigen::Index ng = s_.n_grains;
  const double reach = kDiameter - wake_overlap();  // |r + s u| = reach gives the shift s
  double overlap = 0, shift = 0;
  for (std::size_t m = 0; m < s_.moving_grains; ++m) {
    const auto i = s_.moving[m];
    for (auto k = L.start[i]; k < L.start[i + 1]; ++k) {
      const auto j = L.partner[k];
      const bool wi = woken[i], wj = j < ng && woken[j];
      if (wi == wj) continue;
      // r from the grain awake before to the woken one
      const Eigen::Vector3d r = wi ? Eigen::Vector3d(s_.x.col(i) - s_.x.col(j)) : Eigen::Vector3d(s_.x.col(j) - s_.x.col(i));
      const double r2 = r.squaredNorm();
      if (r2 >= kDiameter * kDiameter) continue;
      overlap = std::max(overlap, kDiameter - std::sqrt(r2));
      if (r2 >= reach * reach) continue;
      const double ru = r.dot(upstream_);
      shift = std::max(shift, -ru + std::sqrt(ru * ru + reach * reach - r2));
    }
  }
  // (Bounded by a quarter of the skin, so that the pair list stays valid for a while: a larger
  // overlap is no slow drift, and what is left of it is released as before.)
  shift = std::min(shift, p_.skin / 4);
  if (shift > 0) {
    const Eigen::Vector3d back = shift * upstream_;
    for (Eigen::Index i = 0; i < ng; ++i)
      if (woken[i]) s_.x.col(i) += back;
    for (const auto i : dormant_list_) s_.x.col(i) += back;
    h_cut_ += shift;  // (the cut moves with the crystal)
    dormant_exit_ = dormant_exit_time();
  }
  last_wake_overlap_ = overlap;
  max_wake_overlap_ = std::max(max_wake_overlap_, overlap);
  last_wake_shift_ = shift;
  wake_shift_ += shift;
}

Simulation::WakeState Simulation::wake_state() const { return {s_.dormant, h_cut_, t_cut_}; }

void Simulation::restore_wake(const WakeState& w) {
  if (static_cast<Eigen::Index>(w.dormant.size()) != s_.n_grains)
    throw std::invalid_argument("restore_wake: one flag per grain expected");
  sync_dormant();
  s_.dormant = w.dormant;
  h_cut_ = w.h_cut;
  t_cut_ = w.t_cut;
  dormant_list_.clear();
  for (Eigen::Index i = 0; i < s_.n_grains; ++i)
    if (s_.dormant[i]) dormant_list_.push_back(static_cast<std::int32_t>(i));
  // The crystal's velocity is that of its grains (bitwise: a dormant grain's velocity is never
  // touched). The constructor could not know it: a resumed system starts from zero velocities.
  wake_on_ = false;
  if (!dormant_list_.empty()) {
    u_rigid_ = s_.v.col(dormant_list_.front());
    for (const auto i : dormant_list_)
      if (s_.v.col(i) != u_rigid_)
        throw std::invalid_argument(fmt::format("restore_wake: dormant grain {} does not move with the crystal", i));
    speed_ = u_rigid_.norm();
    if (!(p_.wake_tol > 0 && speed_ > 0))
      throw std::invalid_argument("restore_wake: dormant grains in a run without a moving crystal");
    upstream_ = -u_rigid_ / speed_;
    wake_on_ = true;
    for (const auto i : dormant_list_) freeze(i);
  }
  dormant_exit_ = dormant_exit_time();
}

void Simulation::rebuild_list() {
  s_.moving.clear();
  for (Eigen::Index i = 0; i < s_.n_grains; ++i)
    if (s_.active[i] && !s_.dormant[i]) s_.moving.push_back(static_cast<std::int32_t>(i));
  s_.moving_grains = s_.moving.size();
  for (Eigen::Index q = 0; q < s_.n_wall; ++q) s_.moving.push_back(static_cast<std::int32_t>(s_.n_grains + q));
  PairList next = build_cell_list(s_.x, s_.moving, s_.n_grains, kDiameter + p_.skin, std::move(s_.list.x_ref));
  // The whole contact state follows its pair into the new slots (springs, flags and the forces
  // of the last computation, which the virial of a frame reads), so a build at any moment leaves
  // the system as it was. Only the pairs in contact have any (System): the other slots get a
  // cleared flag and nothing else.
  carry_contacts(slot_map(s_.list, next));
  s_.list = std::move(next);
  ++s_.list_version;
  ++builds_;
  list_holds_ = false;
}

void Simulation::carry_contacts(const std::vector<std::int32_t>& map) {
  const auto n = static_cast<std::int64_t>(map.size());
  const int h = engine_->history_size();
  const bool spin = s_.has_spin;
  std::vector<char> touching(map.size(), 0);
  decltype(s_.history) history(map.size() * static_cast<std::size_t>(h));  // (not written: System)
  Eigen::Matrix3Xd force(3, n), torque(3, spin ? n : 0);
  const char* was = s_.touching.data();
  const double* old_history = s_.history.data();
#pragma omp parallel for schedule(static)
  for (std::int64_t k = 0; k < n; ++k) {
    const std::int32_t o = map[k];
    if (o < 0 || !was[o]) continue;
    touching[k] = 1;
    std::copy_n(old_history + static_cast<std::int64_t>(o) * h, h, history.data() + k * h);
    force.col(k) = s_.pair_force.col(o);
    if (spin) torque.col(k) = s_.pair_torque.col(o);
  }
  s_.touching = std::move(touching);
  s_.history = std::move(history);
  s_.pair_force = std::move(force);
  if (spin) s_.pair_torque = std::move(torque);
}

void Simulation::compute_forces() { engine_->compute(s_, p_.dt); }

// The integration of one step, for the force engine to call per range of particles (from inside
// its parallel region, or from integrate()). Each thread keeps its own findings; merged after.
class Simulation::Work final : public StepWork {
 public:
  Work(const Integrate& in, const FrontScan& scan, int mode, bool predict, const std::vector<Run>& runs,
       const std::int32_t* dormant, std::int64_t n_dormant, const Eigen::Vector3d& dx_dormant, bool check_dormant,
       int threads)
      : in_(in), scan_(scan), mode_(mode), predict_(predict), runs_(runs), dormant_(dormant), n_dormant_(n_dormant),
        dx_dormant_(dx_dormant), check_dormant_(check_dormant), per_(static_cast<std::size_t>(threads)) {}

  void integrate(std::int64_t m0, std::int64_t m1, int thread) override {
    switch (mode_ * 2 + (predict_ ? 1 : 0)) {
      case 0: run<0, false>(m0, m1, per_[thread]); break;
      case 1: run<0, true>(m0, m1, per_[thread]); break;
      case 2: run<1, false>(m0, m1, per_[thread]); break;
      case 3: run<1, true>(m0, m1, per_[thread]); break;
      default: run<2, false>(m0, m1, per_[thread]); break;
    }
  }
  // Bitwise what the integrator would do with v = v_prev = u0 and a = 0. Dormant grains can leave
  // too (a jet that misses the target, or flies sideways), but not before dormant_exit_.
  void dormant(int thread, int team) override {
    // (locals: the loop's stores and calls could otherwise change every member it reads)
    const std::int32_t* dormant = dormant_;
    double* x = in_.x;
    const Eigen::Vector3d dxd = dx_dormant_;
    const std::int64_t m0 = n_dormant_ * thread / team, m1 = n_dormant_ * (thread + 1) / team;
    if (!check_dormant_) {
      for (std::int64_t m = m0; m < m1; ++m) Eigen::Map<Eigen::Vector3d>(x + 3 * static_cast<std::int64_t>(dormant[m])) += dxd;
      return;
    }
    const FrontScan scan = scan_;
    std::vector<std::int32_t>& leaving = per_[thread].leaving;
    for (std::int64_t m = m0; m < m1; ++m) {
      Eigen::Map<Eigen::Vector3d>(x + 3 * static_cast<std::int64_t>(dormant[m])) += dxd;
      if (scan.leaves(dormant[m])) leaving.push_back(dormant[m]);
    }
  }
  // The merged findings: any particle beyond half the skin now, the bound on the next step
  // (Integrate::Ahead), the grains leaving, and whether a wake is due.
  void merge(bool& moved, Integrate::Ahead& ahead, Scan& found) const {
    for (const auto& t : per_) {
      moved = moved || t.moved;
      ahead.d2 = std::max(ahead.d2, t.ahead.d2);
      ahead.speed = std::max(ahead.speed, t.ahead.speed);
      found.leaving.insert(found.leaving.end(), t.leaving.begin(), t.leaving.end());
      found.wake = found.wake || t.wake;
    }
  }

 private:
  struct alignas(64) Thread {
    bool moved = false, wake = false;
    Integrate::Ahead ahead;
    std::vector<std::int32_t> leaving;  // (allocates only when a grain leaves)
  };
  template <int Mode, bool Predict>
  void run(std::int64_t m0, std::int64_t m1, Thread& t) {
    // Local copies: the shared state is reached through pointers, which every store of a double
    // might alias.
    const Integrate in = in_;
    const FrontScan scan = scan_;
    bool moved = t.moved, wake = t.wake;
    Integrate::Ahead ahead = t.ahead;
    if constexpr (Mode == 0) {
      // The runs of consecutive active particles (Simulation::runs_) that meet [m0, m1), each
      // stepped over its contiguous storage at once; the inactive ones are in no run, skipped as
      // update() skips them.
      const Run* r = std::upper_bound(runs_.data(), runs_.data() + runs_.size(), m0,
                                      [](std::int64_t m, const Run& run) { return m < run.m + run.len; });
      for (const Run* const end = runs_.data() + runs_.size(); r != end && r->m < m1; ++r) {
        const std::int64_t from = std::max(r->m, m0), len = std::min(r->m + r->len, m1) - from;
        const std::int64_t m = from, i = r->i + (from - r->m);
        in.ab2_run<Predict>(i, len, ahead);
        std::int64_t k = 0;
#if defined(__AVX2__)
        for (; k + 4 <= len; k += 4) check_scan4<Predict>(in, scan, m + k, i + k, moved, ahead, t.leaving, wake);
#endif
        for (; k < len; ++k) {
          in.check<Predict>(i + k, moved, ahead);
          scan(m + k, i + k, t.leaving, wake);
        }
      }
    } else {
      for (std::int64_t m = m0; m < m1; ++m)
        if (in.update<Mode, Predict>(m, moved, ahead)) scan(m, in.moving[m], t.leaving, wake);
    }
    t.moved = moved;
    t.wake = wake;
    t.ahead = ahead;
  }
#if defined(__AVX2__)
  // Integrate::check and FrontScan for the four consecutive particles i .. i + 3 (entries m .. m
  // + 3 of System::moving) of a run, four lanes at a time: their positions (and reference
  // positions) are 12 consecutive doubles, turned into x, y and z of the four. The same IEEE
  // operations per particle as the scalar code, so the same findings; the rare particle that
  // leaves or may be the front is then handled alone.
  template <bool Predict>
  [[gnu::always_inline]] static void check_scan4(const Integrate& in, const FrontScan& scan, std::int64_t m,
                                                 std::int64_t i, bool& moved, Integrate::Ahead& ahead,
                                                 std::vector<std::int32_t>& leaving, bool& wake) {
    // (a0 a1 a2 a3, b0 .., c0 ..) = (x0 y0 z0 x1, y1 z1 x2 y2, z2 x3 y3 z3): per component c, the
    // four particles' values.
    auto transpose = [](__m256d a, __m256d b, __m256d c, __m256d& x, __m256d& y, __m256d& z) {
      x = _mm256_permute4x64_pd(_mm256_blend_pd(_mm256_blend_pd(a, b, 0b0100), c, 0b0010), _MM_SHUFFLE(1, 2, 3, 0));
      y = _mm256_permute4x64_pd(_mm256_blend_pd(_mm256_blend_pd(b, a, 0b0010), c, 0b0100), _MM_SHUFFLE(2, 3, 0, 1));
      z = _mm256_permute4x64_pd(_mm256_blend_pd(_mm256_blend_pd(c, b, 0b0010), a, 0b0100), _MM_SHUFFLE(3, 0, 1, 2));
    };
    const double* px = in.x + 3 * i;
    const double* pr = in.x_ref + 3 * i;
    const __m256d a = _mm256_loadu_pd(px), b = _mm256_loadu_pd(px + 4), c = _mm256_loadu_pd(px + 8);
    __m256d dx, dy, dz;
    transpose(_mm256_sub_pd(a, _mm256_loadu_pd(pr)), _mm256_sub_pd(b, _mm256_loadu_pd(pr + 4)),
              _mm256_sub_pd(c, _mm256_loadu_pd(pr + 8)), dx, dy, dz);
    // d2 = (dx^2 + dy^2) + dz^2, as check() sums it from zero
    const __m256d d2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), _mm256_mul_pd(dz, dz));
    if (_mm256_movemask_pd(_mm256_cmp_pd(d2, _mm256_set1_pd(in.limit), _CMP_GT_OQ))) moved = true;
    if constexpr (Predict) {
      const __m128d h = _mm_max_pd(_mm256_castpd256_pd128(d2), _mm256_extractf128_pd(d2, 1));
      ahead.d2 = std::max(ahead.d2, std::max(_mm_cvtsd_f64(h), _mm_cvtsd_f64(_mm_unpackhi_pd(h, h))));
    }
    __m256d x, y, z;
    transpose(a, b, c, x, y, z);
    int leave = 0, high = 0;
    if (m < scan.moving_grains)  // (a run is all grains or all wall particles) x^2 + y^2 > r2 || z < z_min
      leave = _mm256_movemask_pd(_mm256_or_pd(
          _mm256_cmp_pd(_mm256_add_pd(_mm256_mul_pd(x, x), _mm256_mul_pd(y, y)), _mm256_set1_pd(scan.r2), _CMP_GT_OQ),
          _mm256_cmp_pd(z, _mm256_set1_pd(scan.z_min), _CMP_LT_OQ)));
    if (scan.front) {  // height (up_x x + up_y y) + up_z z > h_wake, as Eigen's dot
      const __m256d h = _mm256_add_pd(
          _mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(scan.up[0]), x), _mm256_mul_pd(_mm256_set1_pd(scan.up[1]), y)),
          _mm256_mul_pd(_mm256_set1_pd(scan.up[2]), z));
      high = _mm256_movemask_pd(_mm256_cmp_pd(h, _mm256_set1_pd(scan.h_wake), _CMP_GT_OQ));
    }
    if ((leave | high) == 0) return;  // (nearly always: a loop over the lanes would cost a mispredicted exit)
    for (int l = 0; l < 4; ++l) {
      if (leave >> l & 1) leaving.push_back(static_cast<std::int32_t>(i + l));
      if ((high >> l & 1) && scan.disturbed(m + l, i + l)) wake = true;
    }
  }
#endif
  const Integrate in_;
  const FrontScan scan_;
  const int mode_;
  const bool predict_;
  const std::vector<Run>& runs_;
  const std::int32_t* dormant_;
  const std::int64_t n_dormant_;
  const Eigen::Vector3d dx_dormant_;
  const bool check_dormant_;
  std::vector<Thread> per_;
};

void Simulation::step() {
  const double dt = p_.dt;
  const auto ng = static_cast<std::int64_t>(s_.n_grains);
  const bool euler = !s_.has_history, ab2 = p_.integrator == Integrator::ab2, spin = s_.has_spin;
  // A short pair list is not worth sharing: the step then runs on one thread (bitwise the same
  // results; the several-thread path's fixed costs per step would exceed its gain).
  const bool share = s_.list.size() >= min_pairs_per_thread_ * static_cast<std::size_t>(max_threads());
  if (!share && max_threads() > 1) ++unshared_steps_;
  const ThreadLimit team(share ? max_threads() : 1);
  const int threads = max_threads();
  // AB2 and Euler write the new velocity over v(t - dt) and the next acceleration over a(t - dt):
  // the buffers are swapped first, so that s_.v, s_.a, s_.alpha are where the step's results go.
  if (ab2) {
    s_.v.swap(s_.v_prev);
    s_.a.swap(s_.a_prev);
    if (spin) s_.alpha.swap(s_.alpha_prev);
    s_.has_history = true;
  }
  // The awake particles are integrated (and checked against the list's reference positions: a
  // build is due when one moved more than half the skin), the dormant ones moved rigidly; with
  // AB2, whose step ends there, the scan of post_step is done on the way.
  const double half_skin = (s_.list.cutoff - kDiameter) / 2, limit = half_skin * half_skin;
  const Eigen::Matrix3Xd& x_ref = s_.list.x_ref;
  bool moved = x_ref.cols() != s_.x.cols();
  const Eigen::Vector3d dx_dormant = (ab2 && !euler) ? Eigen::Vector3d(dt * (1.5 * u_rigid_ - 0.5 * u_rigid_))
                                                     : Eigen::Vector3d(dt * u_rigid_);
  const bool check_dormant = s_.time + 10 * dt >= dormant_exit_;  // (10 steps to spare for round-off)
  // Dormant grains move only when their positions are read (system(), a wake, the exit test):
  // until then the steps are counted. Each step adds the same dx_dormant but the first of AB2.
  const bool lazy = !check_dormant && !dormant_list_.empty();
  if (lazy) {
    if (lazy_steps_ > 0 && dx_dormant != lazy_dx_) sync_dormant();
    lazy_dx_ = dx_dormant;
    ++lazy_steps_;
  } else {
    sync_dormant();
  }
  double* v_old = ab2 ? s_.v_prev.data() : s_.v.data();  // v(t), a(t), alpha(t)
  double* a_old = ab2 ? s_.a_prev.data() : s_.a.data();
  double* alpha_old = spin ? (ab2 ? s_.alpha_prev.data() : s_.alpha.data()) : nullptr;
  const Integrate in{s_.x.data(), v_old, a_old, s_.v.data(), s_.a.data(), spin ? s_.w.data() : nullptr,
                     alpha_old, spin ? s_.alpha.data() : nullptr, x_ref.data(), s_.active.data(),
                     s_.moving.data(), dt, limit, ng, spin};
  const FrontScan scan_of{*this, s_.v.data(), static_cast<double>(s_.step + 1) * dt};
  // Several threads, AB2: the integration runs inside the force pass's region (step_and_compute)
  // when the last step showed that no particle will have moved beyond half the skin.
  const bool predict = ab2 && threads > 1;
  const bool fused = predict && !euler && list_holds_;
  if (ab2 && !euler) update_runs();
  Work work(in, scan_of, ab2 ? (euler ? 1 : 0) : 2, predict, runs_, dormant_list_.data(),
            lazy ? 0 : static_cast<std::int64_t>(dormant_list_.size()), dx_dormant, check_dormant, threads);
  const auto builds_before = builds_;
  ++s_.step;
  s_.time = static_cast<double>(s_.step) * dt;
  Integrate::Ahead ahead;
  Scan found;
  if (fused) {
    engine_->step_and_compute(s_, dt, work);
    ++fused_steps_;
    work.merge(moved, ahead, found);
    if (moved) throw std::logic_error("Simulation::step: a particle moved beyond half the skin in a step that had none due");
  } else {
    engine_->split().integrate(s_, work);
    work.merge(moved, ahead, found);
    if (moved) rebuild_list();
    compute_forces();
  }
  if (!ab2) {
    const auto nm = static_cast<std::int64_t>(s_.moving.size());
    const std::int32_t* mv = s_.moving.data();
    const FrontScan vv_scan{*this, s_.v.data(), s_.time};  // (the list, hence moving, may be new)
#pragma omp parallel
    {
      std::vector<std::int32_t> leaving_l;
      bool wake_l = false;
#pragma omp for schedule(static) nowait
      for (std::int64_t m = 0; m < nm; ++m) {
        const auto i = mv[m];
        if (!s_.active[i]) continue;
        s_.v.col(i) += 0.5 * dt * s_.a.col(i);
        if (spin && i < ng) s_.w.col(i) += 0.5 * dt * s_.alpha.col(i);
        vv_scan(m, i, leaving_l, wake_l);
      }
#pragma omp critical
      {
        found.leaving.insert(found.leaving.end(), leaving_l.begin(), leaving_l.end());
        found.wake = found.wake || wake_l;
      }
    }
  }
  const auto wakes_before = wakes_;
  post_step(found);
  // Whether the next step may integrate inside the force pass: no particle will then be beyond
  // half the skin from the reference positions of the list it will use (Integrate::Ahead; after
  // a build here the reference is the current position). After a wake (new grains, not in the
  // bound) the next step checks for itself. The margins cover the round-off of the bound.
  const double reach = (builds_ == builds_before ? std::sqrt(ahead.d2) : 0.0) +
                       std::sqrt(3.0) * dt * ahead.speed * (1 + 1e-12) + 1e-12;
  list_holds_ = predict && wakes_ == wakes_before && reach < half_skin * (1 - 1e-9);
  check_guards();
}

void Simulation::run_until(double t_end) {
  while (s_.time < t_end - 0.5 * p_.dt && in_flight_ > 0) step();
}

// h_wake: post_step wakes when the front comes within wake_margin / 2 of the cut, which has moved
// on with the crystal since t_cut.
Simulation::FrontScan::FrontScan(const Simulation& sim, const double* velocities, double t_next)
    : x(sim.s_.x.data()), v(velocities), r2(sim.zone_.radius * sim.zone_.radius), z_min(sim.zone_.z_min),
      front(sim.wake_on_ && !sim.dormant_list_.empty()), dv_max(sim.p_.wake_tol * sim.speed_),
      h_wake(sim.h_cut_ - sim.speed_ * (t_next - sim.t_cut_) - 0.5 * sim.p_.wake_margin), u(sim.u_rigid_),
      up(sim.upstream_), moving_grains(static_cast<std::int64_t>(sim.s_.moving_grains)) {}

void Simulation::post_step(Scan& scan) {
  const FrontScan scan_of{*this, s_.v.data(), s_.time};
  // The front, when a wake is due: the highest disturbed awake particle (before scattering: the
  // grains leaving now were awake in this step).
  double h_front = -std::numeric_limits<double>::infinity();
  if (scan.wake)
    for (std::size_t m = 0; m < s_.moving.size(); ++m) {
      const auto i = s_.moving[m];
      if (s_.active[i] && scan_of.disturbed(static_cast<std::int64_t>(m), i)) h_front = std::max(h_front, scan_of.height(i));
    }
  if (!scan.leaving.empty()) scatter(scan.leaving);
  if (scan.wake && wake_on_ && !dormant_list_.empty()) wake(h_front);
}

void Simulation::update_runs() {
  if (runs_version_ == s_.list_version && runs_active_changes_ == active_changes_) return;
  runs_version_ = s_.list_version;
  runs_active_changes_ = active_changes_;
  runs_.clear();
  const auto n = static_cast<std::int64_t>(s_.moving.size()), ng = static_cast<std::int64_t>(s_.n_grains);
  for (std::int64_t m = 0; m < n;) {
    const std::int64_t i = s_.moving[m];
    if (!s_.active[i]) {
      ++m;
      continue;
    }
    std::int64_t len = 1;
    while (m + len < n && s_.moving[m + len] == i + len && s_.active[i + len] && (i + len < ng) == (i < ng)) ++len;
    runs_.push_back({m, static_cast<std::int32_t>(i), static_cast<std::int32_t>(len)});
    m += len;
  }
}

// Grains `leaving` (ascending) are about to become inactive: each one in a run splits it in two
// (either may be empty), which is what update_runs gives for the new flags (a run is a maximal
// stretch of consecutive active particles, so its ends stay ends). Dormant grains are in no run.
void Simulation::split_runs(const std::vector<std::int32_t>& leaving) {
  for (const auto i : leaving) {
    auto r = std::upper_bound(runs_.begin(), runs_.end(), i, [](std::int32_t g, const Run& run) { return g < run.i; });
    if (r == runs_.begin()) continue;
    --r;
    const std::int32_t at = i - r->i;
    if (at >= r->len) continue;
    const Run tail{r->m + at + 1, i + 1, r->len - at - 1};
    r->len = at;
    if (tail.len > 0) r = runs_.insert(r + 1, tail) - 1;
    if (r->len == 0) runs_.erase(r);
  }
}

void Simulation::scatter(std::vector<std::int32_t>& leaving) {
  if (leaving.empty()) return;
  std::sort(leaving.begin(), leaving.end());  // records in order of grain index
  // The runs, when current, lose the leaving grains (what update_runs would find anew).
  const bool runs_current = runs_version_ == s_.list_version && runs_active_changes_ == active_changes_;
  ++active_changes_;
  if (runs_current) {
    split_runs(leaving);
    runs_active_changes_ = active_changes_;
  }
  bool from_dormant = false;
  for (const auto i : leaving) {
    s_.active[i] = 0;
    s_.state[i] = 1;
    if (s_.dormant[i]) {
      s_.dormant[i] = 0;
      from_dormant = true;
    }
    --in_flight_;
    scattered_.push_back({i, s_.time, s_.x.col(i), s_.v.col(i)});
    freeze(i);
  }
  if (from_dormant)
    dormant_list_.erase(std::remove_if(dormant_list_.begin(), dormant_list_.end(),
                                       [&](std::int32_t i) { return !s_.active[i]; }),
                        dormant_list_.end());
}

// A particle no step updates any more (scattered, dormant) must read the same in both buffers
// of each pair that step() swaps: its velocity in both, and no acceleration (a dormant grain has
// none; a scattered grain that is still listed until the next build gets zero from the force
// pass).
void Simulation::freeze(Eigen::Index i) {
  s_.v_prev.col(i) = s_.v.col(i);
  s_.a.col(i).setZero();
  s_.a_prev.col(i).setZero();
  if (s_.has_spin) {
    s_.alpha.col(i).setZero();
    s_.alpha_prev.col(i).setZero();
  }
}

void Simulation::check_guards() const {
  if (s_.max_overlap > overlap_limit_ || !std::isfinite(s_.max_overlap)) {
    // Find the pair (serially, only on failure) for the message.
    const auto& L = s_.list;
    for (Eigen::Index i = 0; i < s_.n_grains; ++i)
      for (auto k = L.start[i]; k < L.start[i + 1]; ++k) {
        const auto j = L.partner[k];
        const double ov = kDiameter - (s_.x.col(i) - s_.x.col(j)).norm();
        if (s_.active[i] && s_.active[j] && (ov > overlap_limit_ || !std::isfinite(ov)))
          throw GuardError(fmt::format(
              "overlap {:.4g} d above the limit {:g} d at step {} (t = {:.6g}) between {} {} and {} {}: "
              "the impact is too fast or the time step too long for --normal {} with kn = {:g}",
              ov, overlap_limit_, s_.step, s_.time, "grain", i, j < s_.n_grains ? "grain" : "wall particle",
              j < s_.n_grains ? j : j - s_.n_grains, p_.normal, p_.kn));
      }
  }
  if (s_.step % 64 == 0 && !(s_.x.allFinite() && s_.v.allFinite()))
    for (Eigen::Index i = 0; i < s_.size(); ++i)
      if (!s_.x.col(i).allFinite() || !s_.v.col(i).allFinite())
        throw GuardError(fmt::format("non-finite position or velocity at step {} (t = {:.6g}), particle {}",
                                     s_.step, s_.time, i));
}

std::vector<ScatterRecord> Simulation::take_scattered() {
  std::vector<ScatterRecord> out;
  out.swap(scattered_);
  return out;
}

double Simulation::grain_kinetic_energy() const {
  double e = 0;
  for (Eigen::Index i = 0; i < s_.n_grains; ++i) {
    if (!s_.active[i]) continue;
    e += 0.5 * kMass * s_.v.col(i).squaredNorm();
    if (s_.has_spin) e += 0.5 * kInertia * s_.w.col(i).squaredNorm();
  }
  return e;
}

double Simulation::wall_kinetic_energy() const {
  double e = 0;
  for (Eigen::Index i = s_.n_grains; i < s_.size(); ++i) e += 0.5 * kMass * s_.v.col(i).squaredNorm();
  return e;
}

Eigen::Vector3d Simulation::grain_momentum() const {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (Eigen::Index i = 0; i < s_.n_grains; ++i)
    if (s_.active[i]) p += kMass * s_.v.col(i);
  return p;
}

void Simulation::contact_history(std::vector<std::array<std::int32_t, 2>>& pairs,
                                 std::vector<double>& springs) const {
  pairs.clear();
  springs.clear();
  const int h = engine_->history_size();
  const auto& L = s_.list;
  for (Eigen::Index i = 0; i < s_.n_grains; ++i)
    for (auto k = L.start[i]; k < L.start[i + 1]; ++k) {
      if (!s_.touching[k]) continue;  // (no spring: System)
      const double* sp = h ? &s_.history[static_cast<std::size_t>(k) * h] : nullptr;
      bool nonzero = false;
      for (int c = 0; c < h; ++c) nonzero |= sp[c] != 0;
      if (!nonzero) continue;
      pairs.push_back({static_cast<std::int32_t>(i), L.partner[k]});
      springs.insert(springs.end(), sp, sp + h);
    }
}

void Simulation::restore(const std::vector<std::array<std::int32_t, 2>>& pairs,
                         const std::vector<double>& springs) {
  // A list holding exactly the checkpointed pairs, then remapped onto a fresh list. The pairs
  // come sorted by (i, j) (demrun checks), so pair m is slot m and its springs go there as they are.
  const int h = engine_->history_size();
  s_.list = list_of_pairs(s_.size(), pairs);
  ++s_.list_version;
  s_.history.assign(springs.begin(), springs.begin() + static_cast<std::ptrdiff_t>(pairs.size() * h));
  s_.touching.assign(pairs.size(), 1);  // the checkpointed pairs were in contact
  // Their forces are recomputed by the next step; until then no slot may hold a stale one.
  s_.pair_force.setZero(3, static_cast<Eigen::Index>(pairs.size()));
  if (s_.has_spin) s_.pair_torque.setZero(3, static_cast<Eigen::Index>(pairs.size()));
  in_flight_ = 0;
  for (Eigen::Index i = 0; i < s_.n_grains; ++i) {
    in_flight_ += s_.active[i] != 0;
    if (!s_.active[i]) freeze(i);
  }
  rebuild_list();  // forces and accelerations come from the checkpoint: no recompute
}

}  // namespace gj::dem
