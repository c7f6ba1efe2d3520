#include "dem/simulation.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>

#include <fmt/format.h>

#include "core/threads.hpp"

namespace gj::dem {

Simulation::Simulation(const DemParams::Resolved& params, const ParticleSet& grains,
                       const std::optional<Wall>& wall, Zone zone, double overlap_limit)
    : p_(params), overlap_limit_(overlap_limit), law_(contact_model(params)), engine_(law_->engine(params)),
      scattering_(zone), dormant_(params, zone) {
  const Eigen::Index ng = grains.size(), nw = wall ? wall->size() : 0, n = ng + nw;
  s_.n_grains = ng;
  s_.n_wall = nw;
  s_.x.resize(3, n);
  s_.v.resize(3, n);
  s_.x.leftCols(ng) = grains.position;
  s_.v.leftCols(ng) = grains.velocity;
  if (wall) {
    s_.x.rightCols(nw) = wall->anchor;  // (the particles start at their anchors)
    s_.v.rightCols(nw) = wall->velocity;
    s_.wall = WallTopology(*wall);
  }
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
  s_.input_index.resize(static_cast<std::size_t>(ng));
  std::iota(s_.input_index.begin(), s_.input_index.end(), 0);
  scattering_.count(s_);
  rebuild_list();
  compute_forces();
  if (dormant_.init(s_)) rebuild_list();
}

// --- The pair list -----------------------------------------------------------------------------

void Simulation::rebuild_list() {
  const auto started = std::chrono::steady_clock::now();
  s_.awake.clear();
  for (Eigen::Index i = 0; i < s_.n_grains; ++i)
    if (s_.active[i] && !s_.dormant[i]) s_.awake.push_back(static_cast<std::int32_t>(i));
  s_.awake_grains = s_.awake.size();
  for (Eigen::Index q = 0; q < s_.n_wall; ++q) s_.awake.push_back(static_cast<std::int32_t>(s_.n_grains + q));
  PairList next = build_cell_list(s_.x, s_.awake, s_.n_grains, kDiameter + p_.skin, std::move(s_.list.x_ref));
  // The whole contact state follows its pair into the new slots (springs, flags and the forces
  // of the last computation, which the virial of a frame reads), so a build at any moment leaves
  // the system as it was. Only the pairs in contact have any (System): the other slots get a
  // cleared flag and nothing else.
  carry_contacts(next);
  s_.list = std::move(next);
  ++s_.list_version;
  ++builds_;
  list_holds_ = false;
  times_.builds += std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
}

// The grains that have scattered move before all the others, and each group keeps its order, so
// every grain in flight, awake or dormant, keeps its place relative to the others: each row of
// the next list, each pair's order of additions and every sum over the grains in flight come
// out as they would have, bitwise. The awake grains then lie in few runs of consecutive indices
// (at t = 100 of the standard scene, in one run instead of 511: the integration steps each run
// at once, and the step reads their data from fewer stretches of memory). Only the stretch from
// the first grain in flight to the last scattered one moves: the grains scattered at earlier
// renumberings already lie before it and, in jetgen's order (planes up the jet), the dormant
// crystal above the flow after it, so a renumbering then copies the grains scattered since the
// last one and the awake grains among them. Called just before a build (whose new list has no
// scattered grain): carry_contacts() reads the old list through the two maps. `found` holds
// grain indices of this step: renumbered too.
void Simulation::renumber(Scan& found) {
  const auto ng = static_cast<std::int32_t>(s_.n_grains);
  const char* active = s_.active.data();
  std::int32_t first = 0, last = ng - 1;  // the stretch that moves: [first, last]
  while (first < ng && !active[first]) ++first;
  while (last >= first && active[last]) --last;
  if (last < first) return;  // (already together)
  std::vector<std::int32_t> old_of(static_cast<std::size_t>(ng));  // the old index of each new one
  std::iota(old_of.begin(), old_of.end(), 0);
  std::int32_t* to = old_of.data() + first;
  for (std::int32_t i = first; i <= last; ++i)
    if (!active[i]) *to++ = i;
  for (std::int32_t i = first; i <= last; ++i)
    if (active[i]) *to++ = i;
  std::vector<std::int32_t> new_of(static_cast<std::size_t>(ng));
  for (std::int32_t k = 0; k < ng; ++k) new_of[old_of[k]] = k;
  const std::int32_t n_moved = last + 1 - first;
  Eigen::Matrix3Xd moved(3, n_moved);
  auto columns = [&](Eigen::Matrix3Xd& m) {
    for (std::int32_t k = 0; k < n_moved; ++k) moved.col(k) = m.col(old_of[first + k]);
    m.middleCols(first, n_moved) = moved;
  };
  for (Eigen::Matrix3Xd* m : {&s_.x, &s_.v, &s_.a, &s_.a_prev, &s_.v_prev}) columns(*m);
  if (s_.has_spin)
    for (Eigen::Matrix3Xd* m : {&s_.w, &s_.alpha, &s_.alpha_prev}) columns(*m);
  auto entries = [&](auto& v) {
    const std::vector was(v.begin() + first, v.begin() + last + 1);
    for (std::int32_t k = first; k <= last; ++k) v[k] = was[old_of[k] - first];
  };
  entries(s_.active), entries(s_.state), entries(s_.dormant), entries(s_.input_index);
  dormant_.renumber(new_of);
  for (auto& i : found.leaving) i = new_of[i];
  renumbered_from_ = std::move(old_of);
  renumbered_to_ = std::move(new_of);
  runs_.flags_changed();
}

void Simulation::carry_contacts(const PairList& next) {
  const PairList& from = s_.list;
  const auto n = static_cast<std::int64_t>(next.size());
  const int h = history_stride(engine_->history_size());  // (the padding is carried too)
  const bool spin = s_.has_spin, records = s_.pair_records;  // (without records, no forces to carry)
  std::vector<char> touching(static_cast<std::size_t>(n), 0);
  decltype(s_.history) history(static_cast<std::size_t>(n) * static_cast<std::size_t>(h));  // (not written: System)
  Eigen::Matrix4Xd force(4, n), torque(4, spin ? n : 0);
  const char* was = s_.touching.data();
  const double* old_history = s_.history.data();
  std::int64_t carried = 0;
  // Row by row: each touching pair of the last list is looked up in the same row of the new one
  // (both rows ascend, so one pass along the new row serves the whole old row); a row's new slots
  // are written by its iteration alone.
  // After renumber(), the old list's rows and partners are in the old numbering: row i of the
  // new list is old row renumbered_from_[i], and an old partner j a grain is grain
  // renumbered_to_[j] now (a partner that has scattered meanwhile is in no new row).
  const auto rows = static_cast<std::int64_t>(std::min(from.particles(), next.particles()));
  const bool renumbered = !renumbered_from_.empty();
  const std::int32_t* old_of = renumbered_from_.data();
  const std::int32_t* new_of = renumbered_to_.data();
  const Eigen::Index ng = s_.n_grains;
  const char* active = s_.active.data();
#pragma omp parallel for schedule(dynamic, 256) reduction(+ : carried)
  for (std::int64_t i = 0; i < rows; ++i) {
    std::int32_t k = next.start[i];
    const std::int32_t k_end = next.start[i + 1];
    const std::int64_t row = renumbered && i < ng ? old_of[i] : i;
    for (std::int32_t o = from.start[row]; o < from.start[row + 1]; ++o) {
      if (!was[o]) continue;
      std::int32_t j = from.partner[o];
      if (renumbered && j < ng) {
        j = new_of[j];
        if (!active[j]) continue;
      }
      while (k < k_end && next.partner[k] < j) ++k;
      if (k == k_end) break;
      if (next.partner[k] != j) continue;
      touching[k] = 1;
      ++carried;
      std::copy_n(old_history + static_cast<std::int64_t>(o) * h, h, history.data() + static_cast<std::int64_t>(k) * h);
      if (!records) continue;
      force.col(k) = s_.pair_force.col(o);
      if (spin) torque.col(k) = s_.pair_torque.col(o);
    }
  }
  contacts_at_builds_ += carried;
  s_.touching = std::move(touching);
  s_.history = std::move(history);
  s_.pair_force = std::move(force);
  if (spin) s_.pair_torque = std::move(torque);
  renumbered_from_.clear();
  renumbered_to_.clear();
}

void Simulation::compute_forces() { engine_->compute(s_, p_.dt); }

// --- The step ----------------------------------------------------------------------------------

// A step, as its stages:
//  1. AB2 and Euler: the buffers swapped (the new velocity and the next acceleration go where
//     v(t - dt) and a(t - dt) were);
//  2. the stage's integration of the awake particles (Stage, dem/integrate.hpp) and the dormant
//     grains' rigid move (DormantCrystal::step), with the end-of-step scan on the way (AB2,
//     Euler: FrontScan, dem/step_scan.hpp); inside the force pass when the list holds (several
//     threads, AB2), otherwise
//  3. a pair-list build if a particle moved more than half the skin, then the forces;
//  4. velocity Verlet: its second half-kick, with the scan (verlet_second_half);
//  5. post_step: scattering, then any wake the front calls for;
//  6. whether the next step may integrate inside the force pass; the guards.
void Simulation::step() {
  // Each part's wall time (StepTimes): a lap of the clock, less the builds timed within it.
  using Clock = std::chrono::steady_clock;
  auto mark = Clock::now();
  double builds_at_mark = times_.builds;
  auto lap = [&](double& part) {
    const auto now = Clock::now();
    part += std::chrono::duration<double>(now - mark).count() - (times_.builds - builds_at_mark);
    mark = now;
    builds_at_mark = times_.builds;
  };
  const double dt = p_.dt;
  const bool euler = !s_.has_previous_step, ab2 = p_.integrator == Integrator::ab2, spin = s_.has_spin;
  // A short pair list is not worth sharing: the step then runs on one thread (bitwise the same
  // results; the several-thread path's fixed costs per step would exceed its gain).
  // A longer one runs on the team or on one thread as team_choice_ has found faster (its steps
  // timed for it).
  const bool share = s_.list.size() >= min_pairs_per_thread_ * static_cast<std::size_t>(max_threads());
  if (!share && max_threads() > 1) ++unshared_steps_;
  const bool timed = share && max_threads() > 1 && team_choice_.adaptive();
  const auto started = mark;
  const ThreadLimit team(share && team_choice_.team() ? max_threads() : 1);
  const int threads = max_threads();
  const Stage stage = !ab2 ? Stage::verlet_first_half : euler ? Stage::euler_start : Stage::ab2;
  // 1. AB2 and Euler write the new velocity over v(t - dt) and the next acceleration over
  // a(t - dt): the buffers are swapped first, so that s_.v, s_.a, s_.alpha are where the step's
  // results go.
  if (ab2) {
    s_.v.swap(s_.v_prev);
    s_.a.swap(s_.a_prev);
    if (spin) s_.alpha.swap(s_.alpha_prev);
    s_.has_previous_step = true;
  }
  // 2. The awake particles are integrated (and checked against the list's reference positions: a
  // build is due when one moved more than half the skin), the dormant ones moved rigidly; with
  // AB2, whose step ends there, the scan of post_step is done on the way.
  const double half_skin = (s_.list.cutoff - kDiameter) / 2, limit = half_skin * half_skin;
  bool moved = s_.list.x_ref.cols() != s_.x.cols();
  lap(times_.other);
  const DormantMove dormant_move = dormant_.step(s_, dt, stage == Stage::ab2, s_.time);
  const Integrate in = integration(ab2, limit);
  const FrontScan scan_of = scan_at(s_.v.data(), static_cast<double>(s_.step + 1) * dt);
  // Several threads, AB2: the integration runs inside the force pass's region (step_and_compute)
  // when the last step showed that no particle will have moved beyond half the skin.
  const bool predict = ab2 && threads > 1;
  const bool fused = predict && !euler && list_holds_;
  if (stage == Stage::ab2) runs_.update(s_);
  IntegrationWork work(in, scan_of, stage, predict, runs_.runs(), dormant_move, threads);
  const auto builds_before = builds_;
  ++s_.step;
  s_.time = static_cast<double>(s_.step) * dt;
  Integrate::Ahead ahead;
  Scan found;
  if (fused) {
    lap(times_.integration);  // (the dormant crystal's move, the integration's set-up)
    engine_->step_and_compute(s_, dt, work);
    ++fused_steps_;
    work.merge(moved, ahead, found);
    lap(times_.forces);
    if (moved) throw std::logic_error("Simulation::step: a particle moved beyond half the skin in a step that had none due");
  } else {
    engine_->split().integrate(s_, work);
    work.merge(moved, ahead, found);
    // 3. The list rebuilt if due, the forces.
    if (moved && renumber_every_ > 0 && builds_ % renumber_every_ == 0) renumber(found);
    if (moved) rebuild_list();
    lap(times_.integration);
    compute_forces();
    lap(times_.forces);
  }
  // 4. Velocity Verlet's second half-kick, on the list's awake particles (the list, hence
  // awake list, may be new).
  if (stage == Stage::verlet_first_half) verlet_second_half(s_, dt, scan_at(s_.v.data(), s_.time), found);
  lap(times_.integration);
  // 5. Scattering and wakes.
  const auto wakes_before = dormant_.wakes();
  post_step(found);
  lap(times_.scattering);
  // 6. Whether the next step may integrate inside the force pass: no particle will then be beyond
  // half the skin from the reference positions of the list it will use (Integrate::Ahead; after
  // a build here the reference is the current position). After a wake (new grains, not in the
  // bound) the next step checks for itself. The margins cover the round-off of the bound.
  const double reach = (builds_ == builds_before ? std::sqrt(ahead.d2) : 0.0) +
                       std::sqrt(3.0) * dt * ahead.speed * (1 + 1e-12) + 1e-12;
  list_holds_ = predict && dormant_.wakes() == wakes_before && reach < half_skin * (1 - 1e-9);
  check_guards();
  lap(times_.other);
  if (timed) team_choice_.record(std::chrono::duration<double>(mark - started).count());
}

// The integrator's view of the state after step() has swapped the buffers (ab2): v(t), a(t),
// alpha(t) where they are now, the new velocity and the next acceleration into s_.v, s_.a, s_.alpha.
Integrate Simulation::integration(bool ab2, double limit) {
  const bool spin = s_.has_spin;
  double* v_old = ab2 ? s_.v_prev.data() : s_.v.data();  // v(t), a(t), alpha(t)
  double* a_old = ab2 ? s_.a_prev.data() : s_.a.data();
  double* alpha_old = spin ? (ab2 ? s_.alpha_prev.data() : s_.alpha.data()) : nullptr;
  return {s_.x.data(), v_old, a_old, s_.v.data(), s_.a.data(), spin ? s_.w.data() : nullptr,
          alpha_old, spin ? s_.alpha.data() : nullptr, s_.list.x_ref.data(), s_.active.data(),
          s_.awake.data(), p_.dt, limit, s_.n_grains, spin};
}

void Simulation::run_until(double t_end) {
  while (s_.time < t_end - 0.5 * p_.dt && in_flight() > 0) step();
}

void Simulation::post_step(Scan& scan) {
  const FrontScan scan_of = scan_at(s_.v.data(), s_.time);
  // The front, when a wake is due: the highest disturbed awake particle (before scattering: the
  // grains leaving now were awake in this step).
  double h_front = -std::numeric_limits<double>::infinity();
  if (scan.wake)
    for (std::size_t m = 0; m < s_.awake.size(); ++m) {
      const auto i = s_.awake[m];
      if (s_.active[i] && scan_of.disturbed(static_cast<std::int64_t>(m), i)) h_front = std::max(h_front, scan_of.height(i));
    }
  if (!scan.leaving.empty()) scatter(scan.leaving);
  if (scan.wake && dormant_.can_wake()) wake(h_front);
}

void Simulation::scatter(std::vector<std::int32_t>& leaving) {
  if (leaving.empty()) return;
  std::sort(leaving.begin(), leaving.end());  // records in order of grain index
  runs_.leave(s_, leaving);  // (what Runs::update would find anew)
  if (scattering_.scatter(s_, leaving)) dormant_.forget_scattered(s_);
}

// A wake: the grains below the new cut wake, the list is rebuilt with them, and the crystal moves
// back until their overlaps with the grains awake before are what the tolerance allows.
void Simulation::wake(double h_front) {
  const std::vector<char> woken = dormant_.release(s_, h_front);
  if (woken.empty()) return;
  rebuild_list();
  dormant_.settle(s_, woken, wake_overlap());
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
              ov, overlap_limit_, s_.step, s_.time, "grain", s_.input_index[static_cast<std::size_t>(i)],
              j < s_.n_grains ? "grain" : "wall particle",
              j < s_.n_grains ? s_.input_index[static_cast<std::size_t>(j)] : j - s_.n_grains, p_.normal, p_.kn));
      }
  }
  if (s_.step % 64 == 0 && !(s_.x.allFinite() && s_.v.allFinite()))
    for (Eigen::Index i = 0; i < s_.size(); ++i)
      if (!s_.x.col(i).allFinite() || !s_.v.col(i).allFinite())
        throw GuardError(fmt::format("non-finite position or velocity at step {} (t = {:.6g}), particle {}",
                                     s_.step, s_.time,
                                     i < s_.n_grains ? s_.input_index[static_cast<std::size_t>(i)] : i));
}

}  // namespace gj::dem
