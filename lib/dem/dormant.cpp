#include "dem/dormant.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include <fmt/format.h>

#include "core/repeat_add.hpp"
#include "dem/integrate.hpp"

namespace gj::dem {

// The jet (docs/MODEL.md) starts as a crystal whose grains all move at u0 and do not touch. Until a
// disturbance reaches them they move rigidly: no contact force, no change of velocity. The
// disturbance from the impact runs up the crystal as sound and decays there exponentially
// (docs/PERFORMANCE.md, "The dormant crystal", has it measured). Such grains are "dormant": they
// leave the pair list and the force loop and are moved by x += dt u0 (what the integrators give
// them bitwise: a = 0, v = v_prev = u0). Those steps are only counted, and applied when the
// positions are read (system(), a wake, the exit test near exit_time()): repeat_add gives k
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
// (settle()). wake_tol = 0 turns it all off; gravity (a != 0) and grains that touch or move at
// other velocities never sleep.
//
// The default wake_tol = 1e-4 leaves out velocity deviations below 1e-4 u0 in the incoming
// crystal (kinetic energy below 1e-8 of the jet's, temperatures below 1e-8 u0^2 where the flow
// near the target has 1e-2): the largest tolerance whose observables near the target stay within
// the chaos between runs that differ in round-off only (docs/PERFORMANCE.md, "The dormant
// crystal", has the measurements).

bool DormantCrystal::init(System& s) {
  const Eigen::Index ng = s.n_grains;
  if (tol_ <= 0 || ng == 0) return false;
  u_ = s.v.col(0);
  speed_ = u_.norm();
  if (!(speed_ > 0)) return false;
  up_ = -u_ / speed_;
  on_ = true;
  // Grains that touch something, feel a force, spin or move otherwise are awake from the start
  // and, like the wall, define the first front.
  std::vector<char> eligible(ng, 1);
  const auto& L = s.list;
  for (Eigen::Index i = 0; i < ng; ++i)
    for (auto k = L.start[i]; k < L.start[i + 1]; ++k)
      if (s.touching[k]) {
        eligible[i] = 0;
        if (L.partner[k] < ng) eligible[L.partner[k]] = 0;
      }
  double h_front = -std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < s.size(); ++i) {
    bool ok = i < ng && eligible[i] && s.v.col(i) == u_ && s.a.col(i).isZero(0);
    if (ok && s.has_spin) ok = s.w.col(i).isZero(0);
    if (i < ng) eligible[i] = ok;
    if (!ok) h_front = std::max(h_front, up_.dot(s.x.col(i)));
  }
  h_cut_ = h_front + margin_;
  t_cut_ = s.time;
  for (Eigen::Index i = 0; i < ng; ++i)
    if (eligible[i] && up_.dot(s.x.col(i)) > h_cut_) {
      s.dormant[i] = 1;
      list_.push_back(static_cast<std::int32_t>(i));
      freeze(s, i);  // v = v_prev = u0, a = a_prev = 0
    }
  exit_ = exit_time(s);
  return !list_.empty();
}

// The earliest time a dormant grain, moving on at u0, would leave the zone (infinity: never).
// Wakes and scattering only remove dormant grains, so the value stays a safe lower bound; each
// wake computes it anew (later: the lowest dormant grains have woken).
double DormantCrystal::exit_time(const System& s) const {
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::Vector3d& u = u_;
  const double R2 = zone_.radius * zone_.radius, a = u.x() * u.x() + u.y() * u.y();
  double first = inf;
  for (const auto i : list_) {
    const Eigen::Vector3d p = s.x.col(i);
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
  return s.time + first;
}

// The lazy_steps_ rigid steps of lazy_dx_ owed to the dormant grains, bitwise as that many steps
// would give them (gj::repeat_add); the debt is cleared.
void DormantCrystal::catch_up(System& s) {
  const auto n = static_cast<std::int64_t>(list_.size());
  const std::int64_t k = lazy_steps_;
  const Eigen::Vector3d dx = lazy_dx_;
  double* x = s.x.data();
  const std::int32_t* dormant = list_.data();
#pragma omp parallel for schedule(static) if (n > 4096)
  for (std::int64_t m = 0; m < n; ++m)
    for (int c = 0; c < 3; ++c) {
      double& xc = x[3 * static_cast<std::int64_t>(dormant[m]) + c];
      xc = repeat_add(xc, dx[c], k);
    }
  lazy_steps_ = 0;
}

DormantMove DormantCrystal::step(System& s, double dt, bool ab2_step, double time) {
  // What the integrator gives a grain with v = v_prev = u0 and a = 0.
  const Eigen::Vector3d dx = ab2_step ? Eigen::Vector3d(dt * (1.5 * u_ - 0.5 * u_)) : Eigen::Vector3d(dt * u_);
  const bool check = time + 10 * dt >= exit_;  // (10 steps to spare for round-off)
  // Dormant grains move only when their positions are read (system(), a wake, the exit test):
  // until then the steps are counted. Each step adds the same dx but the first of AB2.
  const bool lazy = !check && !list_.empty();
  if (lazy) {
    if (lazy_steps_ > 0 && dx != lazy_dx_) sync(s);
    lazy_dx_ = dx;
    ++lazy_steps_;
  } else {
    sync(s);
  }
  return {list_.data(), lazy ? 0 : static_cast<std::int64_t>(list_.size()), dx, check};
}

// h_wake: a wake is due when the front comes within wake_margin / 2 of the cut, which has moved
// on with the crystal since t_cut.
WakeFront DormantCrystal::front(double t_next) const {
  return {can_wake(), tol_ * speed_, h_cut_ - speed_ * (t_next - t_cut_) - 0.5 * margin_, u_, up_};
}

std::vector<char> DormantCrystal::release(System& s, double h_front) {
  sync(s);
  h_cut_ = h_front + margin_;
  t_cut_ = s.time;
  std::size_t kept = 0;
  std::vector<char> woken(s.n_grains, 0);
  for (const auto i : list_) {
    if (up_.dot(s.x.col(i)) > h_cut_) {
      list_[kept++] = i;
      continue;
    }
    woken[i] = 1;
    s.dormant[i] = 0;
    s.v_prev.col(i) = u_;
    s.a_prev.col(i).setZero();
    s.a.col(i).setZero();
  }
  if (kept == list_.size()) return {};
  list_.resize(kept);
  exit_ = exit_time(s);  // (later now: the lowest dormant grains have woken)
  ++wakes_;
  return woken;
}

void DormantCrystal::settle(System& s, const std::vector<char>& woken, double tolerated) {
  // The crystal was moved rigidly, the awake grains below the cut a little slower (by up to
  // wake_tol): the dormant crystal has run into them, and the grains woken now overlap those
  // awake before. Released, the overlap would send a pulse of about the speed it stores (for
  // Hooke's law overlap x sqrt(2 k_n / m))
  // up the crystal, far above the tolerance, which wakes the crystal ahead at once and leaves it
  // looser than computed (docs/PERFORMANCE.md, "The dormant crystal"). So
  // the woken and the dormant grains move back along the jet, rigidly, by the least distance
  // that brings every such overlap down to what the tolerance allows, `tolerated`: released,
  // that gives a pair a relative velocity of at most wake_tol |u0|. (The move stands for the
  // compression the crystal ahead would have taken up.)
  const auto& L = s.list;
  const Eigen::Index ng = s.n_grains;
  const double reach = kDiameter - tolerated;  // |r + s u| = reach gives the shift s
  double overlap = 0, shift = 0;
  for (std::size_t m = 0; m < s.awake_grains; ++m) {
    const auto i = s.awake[m];
    for (auto k = L.start[i]; k < L.start[i + 1]; ++k) {
      const auto j = L.partner[k];
      const bool wi = woken[i], wj = j < ng && woken[j];
      if (wi == wj) continue;
      // r from the grain awake before to the woken one
      const Eigen::Vector3d r = wi ? Eigen::Vector3d(s.x.col(i) - s.x.col(j)) : Eigen::Vector3d(s.x.col(j) - s.x.col(i));
      const double r2 = r.squaredNorm();
      if (r2 >= kDiameter * kDiameter) continue;
      overlap = std::max(overlap, kDiameter - std::sqrt(r2));
      if (r2 >= reach * reach) continue;
      const double ru = r.dot(up_);
      shift = std::max(shift, -ru + std::sqrt(ru * ru + reach * reach - r2));
    }
  }
  // (Bounded by a quarter of the skin, so that the pair list stays valid for a while: a larger
  // overlap is no slow drift, and what is left of it is released as before.)
  shift = std::min(shift, skin_ / 4);
  if (shift > 0) {
    const Eigen::Vector3d back = shift * up_;
    for (Eigen::Index i = 0; i < ng; ++i)
      if (woken[i]) s.x.col(i) += back;
    for (const auto i : list_) s.x.col(i) += back;
    h_cut_ += shift;  // (the cut moves with the crystal)
    exit_ = exit_time(s);
  }
  last_overlap_ = overlap;
  max_overlap_ = std::max(max_overlap_, overlap);
  last_shift_ = shift;
  total_shift_ += shift;
}

void DormantCrystal::forget_scattered(const System& s) {
  list_.erase(std::remove_if(list_.begin(), list_.end(), [&](std::int32_t i) { return !s.active[i]; }), list_.end());
}

void DormantCrystal::restore(System& s, const WakeState& w) {
  if (static_cast<Eigen::Index>(w.dormant.size()) != s.n_grains)
    throw std::invalid_argument("restore_wake: one flag per grain expected");
  sync(s);
  s.dormant = w.dormant;
  h_cut_ = w.h_cut;
  t_cut_ = w.t_cut;
  list_.clear();
  for (Eigen::Index i = 0; i < s.n_grains; ++i)
    if (s.dormant[i]) list_.push_back(static_cast<std::int32_t>(i));
  // The crystal's velocity is that of its grains (bitwise: a dormant grain's velocity is never
  // touched). The constructor could not know it: a resumed system starts from zero velocities.
  on_ = false;
  if (!list_.empty()) {
    u_ = s.v.col(list_.front());
    for (const auto i : list_)
      if (s.v.col(i) != u_)
        throw std::invalid_argument(fmt::format("restore_wake: dormant grain {} does not move with the crystal", i));
    speed_ = u_.norm();
    if (!(tol_ > 0 && speed_ > 0))
      throw std::invalid_argument("restore_wake: dormant grains in a run without a moving crystal");
    up_ = -u_ / speed_;
    on_ = true;
    for (const auto i : list_) freeze(s, i);
  }
  exit_ = exit_time(s);
}

}  // namespace gj::dem
