// Long runs: hard cases that only show after many steps. Label `stability-long`, not in
// the default `make -f Makefile.runs test`; run them with `make -f Makefile.runs stability-long`.
// Each drives lib/dem's Simulation directly and watches, every step, the total mechanical energy
// (kinetic + gravity + contact springs + tethers + links), which must never grow where nothing
// drives the system, and the overlap, which must stay bounded.
#include <catch2/catch.hpp>

#include <cmath>

#include "dem/simulation.hpp"
#include "scene/wall.hpp"

using namespace gj::dem;
using Eigen::Vector3d;

namespace {

constexpr double kSqrt3 = 1.7320508075688772;

gj::Wall target(double diameter) {
  gj::scene::WallSpec ws;
  ws.diameter = diameter;
  return gj::scene::build_wall(ws);
}

gj::ParticleSet one_grain(const Vector3d& x, const Vector3d& v, const Vector3d& w) {
  gj::ParticleSet p;
  p.resize(1);
  p.position.col(0) = x;
  p.velocity.col(0) = v;
  p.angular_velocity = Eigen::Matrix3Xd(w);
  return p;
}

// Total mechanical energy: kinetic (grains with spin, wall) + gravity on the grains + the normal
// and tangential contact springs + the tethers and links (docs/MODEL.md's contact law and scene).
double mechanical_energy(const Simulation& sim) {
  const System& s = sim.system();
  const auto& p = sim.params();
  double e = sim.grain_kinetic_energy() + sim.wall_kinetic_energy();
  for (Eigen::Index i = 0; i < s.n_grains; ++i)
    if (s.active[i]) e -= kMass * p.gravity.dot(s.x.col(i));
  const auto& L = s.list;
  const int h = s.has_spin ? 3 : 0;
  for (Eigen::Index i = 0; i < s.n_grains; ++i)
    for (auto k = L.start[i]; k < L.start[i + 1]; ++k) {
      if (!s.touching[k]) continue;
      const double delta = kDiameter - (s.x.col(i) - s.x.col(L.partner[k])).norm();
      if (delta > 0) e += 0.5 * p.kn * delta * delta;
      if (h) e += 0.5 * p.kt * Eigen::Map<const Vector3d>(&s.history[static_cast<std::size_t>(k) * history_stride(h)]).squaredNorm();
    }
  const Eigen::Index ng = s.n_grains;
  for (Eigen::Index q = 0; q < s.n_wall; ++q) e += 0.5 * p.kp * (s.x.col(ng + q) - s.wall.anchor.col(q)).squaredNorm();
  for (std::size_t k = 0; k < s.wall.links.size(); ++k) {
    const double stretch = (s.x.col(ng + s.wall.links[k][0]) - s.x.col(ng + s.wall.links[k][1])).norm() - s.wall.rest[k];
    e += 0.5 * p.kp * stretch * stretch;
  }
  return e;
}

// Watches the energy over a run: the largest rise above the lowest energy seen so far.
struct EnergyWatch {
  double lowest = std::numeric_limits<double>::infinity(), largest_rise = 0;
  void see(double e) {
    largest_rise = std::max(largest_rise, e - lowest);
    lowest = std::min(lowest, e);
  }
};

// The wall particle under (x, y) closest to the target's centre, and the lattice hollow next to
// the centre: the grain touches the three wall particles at (0,0), (1,0), (1/2, sqrt3/2).
const Vector3d kHollow(0.5, kSqrt3 / 6, -0.5 + std::sqrt(2.0 / 3.0));
const double kCosContact = std::sqrt(2.0 / 3.0);  // n_z of each of the three contacts
const double kSinContact = std::sqrt(1.0 / 3.0);  // |n_horizontal|

}  // namespace

TEST_CASE("a grain resting on the target for 10^6 steps settles at the static overlap, energy never grows",
          "[stability-long]") {
  DemParams dp;
  dp.mu = 0;  // frictionless: the static overlap follows from the normal springs alone
  const double g = 1.0;
  dp.gravity = Vector3d(0, 0, -g);
  const auto p = dp.resolve(true);
  // Dropped from 0.02 d above touching into the hollow of three wall particles.
  Simulation sim(p, one_grain(kHollow + Vector3d(0, 0, 0.02), Vector3d::Zero(), Vector3d::Zero()), target(5), Zone{7.5, -5});
  EnergyWatch watch, settled;  // over the whole run, and after the first 100 d/u0
  const double e0 = mechanical_energy(sim);
  watch.see(e0);
  double max_overlap = 0;
  bool finite = true;
  const std::int64_t steps = 1'000'000;
  for (std::int64_t k = 0; k < steps; ++k) {
    sim.step();
    max_overlap = std::max(max_overlap, sim.system().max_overlap);
    const double e = mechanical_energy(sim);
    watch.see(e);
    if (sim.system().time > 100) settled.see(e);
    if (k % 1000 == 0) finite = finite && sim.system().x.allFinite() && sim.system().v.allFinite();
  }
  const System& s = sim.system();
  CHECK(finite);
  CHECK(sim.in_flight() == 1);
  CHECK(s.step == steps);
  // While it bounces, AB2 may lift the energy for a step or two by ~(omega dt)^2 of the impact
  // energy where a contact opens or turns (omega dt = 0.06 for the three contacts): a fraction
  // of a percent of what the drop released, and never more. Once settled, over the remaining
  // 950,000 steps, nothing creeps: the energy does not rise above round-off.
  const double released = e0 - watch.lowest;
  INFO("largest energy rise " << watch.largest_rise << ", after t = 100: " << settled.largest_rise
                              << ", released " << released);
  CHECK(watch.largest_rise < 5e-3 * released);
  CHECK(settled.largest_rise < 1e-14);
  // At rest: the grain and the wall still.
  CHECK(s.v.cwiseAbs().maxCoeff() < 1e-10);
  // The tethers carry the weight: sum over wall particles of k_p (anchor_z - z) = m g.
  double tether = 0;
  for (Eigen::Index q = 0; q < s.n_wall; ++q) tether += p.kp * (s.wall.anchor(2, q) - s.x(2, 1 + q));
  CHECK(tether == Approx(kMass * g).epsilon(1e-8));
  // Three contacts, each at the static overlap m g / (3 k_n n_z) of the ideal hollow (the wall
  // tilts under the load by a few 1e-3 rad, so 1 %).
  const double static_overlap = kMass * g / (3 * p.kn * kCosContact);
  CHECK(s.contacts == 3);
  CHECK(s.max_overlap == Approx(static_overlap).epsilon(0.01));
  double weight = 0;  // sum of k_n delta n_z over the contacts: the grain's weight
  for (auto k = s.list.start[0]; k < s.list.start[1]; ++k) {
    if (!s.touching[k]) continue;
    const Vector3d r = s.x.col(0) - s.x.col(s.list.partner[k]);
    const double delta = kDiameter - r.norm();
    CHECK(delta == Approx(static_overlap).epsilon(0.01));
    weight += p.kn * delta * r.normalized()(2);
  }
  CHECK(weight == Approx(kMass * g).epsilon(1e-8));
  // The landing was gentle and the overlap never ran away.
  CHECK(max_overlap < 10 * static_overlap);
}

TEST_CASE("a grain spinning in a hollow slides at the Coulomb limit until it stops, the spring held there",
          "[stability-long]") {
  DemParams dp;
  dp.mu = 0.1;
  dp.eta_t = 0.0;  // the spring alone carries the tangential force: |k_t delta_t| = mu F_n
  const double g = 1.0, w0 = 60.0;
  dp.gravity = Vector3d(0, 0, -g);
  const auto p = dp.resolve(true);
  // Resting height of the frictionless case, spinning about z: each contact point slides
  // azimuthally at (d/2) w |n_h|, the friction torque is 3 (d/2) mu F_n |n_h| with
  // 3 F_n n_z = m g, so the spin decays linearly: dw/dt = -(d/2) mu m g tan(theta) / I.
  const double static_overlap = kMass * g / (3 * p.kn * kCosContact);
  const Vector3d x0 = kHollow - Vector3d(0, 0, static_overlap * kCosContact);
  Simulation sim(p, one_grain(x0, Vector3d::Zero(), Vector3d(0, 0, w0)), target(5), Zone{7.5, -5});
  const double decel = (kDiameter / 2) * p.mu * kMass * g * (kSinContact / kCosContact) / kInertia;
  const double t_stop = w0 / decel;  // 170 d/u0: 85,000 steps of sliding
  EnergyWatch watch;
  watch.see(mechanical_energy(sim));
  double worst_coulomb = 0, spring_max = 0, spring_min = std::numeric_limits<double>::infinity();
  double t_half = -1, t_95 = -1;  // when the spin passed w0/2 and 0.05 w0
  std::int64_t sliding_steps = 0;
  const System& s = sim.system();
  while (s.time < 1.3 * t_stop) {
    sim.step();
    watch.see(mechanical_energy(sim));
    const double w = s.w(2, 0);
    if (t_half < 0 && w < w0 / 2) t_half = s.time;
    if (t_95 < 0 && w < 0.05 * w0) t_95 = s.time;
    if (w > 0.05 * w0) {  // clearly sliding: every contact at the Coulomb limit
      ++sliding_steps;
      for (auto k = s.list.start[0]; k < s.list.start[1]; ++k) {
        if (!s.touching[k]) continue;
        const Vector3d n = (s.x.col(0) - s.x.col(s.list.partner[k])).normalized();
        const Vector3d f = s.pair_force.col(k).head<3>();
        const double f_n = f.dot(n), f_t = (f - f_n * n).norm();
        worst_coulomb = std::max(worst_coulomb, std::abs(f_t - p.mu * std::max(f_n, 0.0)) / (p.mu * f_n));
        const double spring = Eigen::Map<const Vector3d>(&s.history[static_cast<std::size_t>(k) * history_stride(3)]).norm();
        spring_max = std::max(spring_max, spring * p.kt / (p.mu * f_n));
        spring_min = std::min(spring_min, spring * p.kt / (p.mu * f_n));
      }
    }
  }
  INFO("sliding steps " << sliding_steps << ", Coulomb error " << worst_coulomb << ", spring/limit in ["
                        << spring_min << ", " << spring_max << "]");
  CHECK(sliding_steps > 75'000);
  CHECK(worst_coulomb < 1e-9);  // |F_t| = mu F_n at every sliding step
  CHECK(spring_max < 1 + 1e-9);  // the spring is held at the limit: it neither grows ...
  CHECK(spring_min > 1 - 1e-9);  // ... nor collapses over 75,000 steps
  // The spin-down of Coulomb friction is linear (constant torque): 95 % of the spin is gone at
  // 1.9 times the half-time. Its rate is that of the ideal hollow within 3 %: the load and the
  // drag spread the three wall particles (by ~0.003 d), which steepens the contacts.
  CHECK(t_95 == Approx(1.9 * t_half).epsilon(0.005));
  CHECK(t_half == Approx(0.5 * t_stop).epsilon(0.03));
  CHECK(std::abs(s.w(2, 0)) < 1e-3 * w0);  // stopped, and stuck: no reversal
  CHECK(s.max_overlap < 2 * static_overlap);
  CHECK(sim.in_flight() == 1);
  INFO("largest energy rise " << watch.largest_rise);
  CHECK(watch.largest_rise < 1e-9);
}

TEST_CASE("a kicked wall particle rings down: energy decays, at the rate its tether's dashpot sets",
          "[stability-long]") {
  // No grains. A kick along z: to first order the links do not stretch (they lie in the plane),
  // so the particle is a damped oscillator on its tether, k_p and eta_p: its energy decays as
  // exp(-eta_p t / m), oscillating at omega = sqrt(k_p/m - (eta_p/2m)^2).
  gj::ParticleSet none;
  none.resize(0);
  for (const double eta_p : {0.2, 14.4}) {  // lightly damped, and the default 5 eta_n (overdamped)
    INFO("eta_p = " << eta_p);
    DemParams dp;
    dp.eta_p = eta_p;
    const auto p = dp.resolve(true);
    gj::Wall wall = target(9);
    Eigen::Index centre = -1;  // the wall particle at the centre of the target
    for (Eigen::Index q = 0; q < wall.anchor.cols(); ++q)
      if (wall.anchor.col(q).head<2>().norm() < 1e-9) centre = q;
    REQUIRE(centre >= 0);
    wall.velocity(2, centre) = -0.5;  // a grain's impact, as a kick
    wall.velocity(0, (centre + 1) % wall.anchor.cols()) = 0.3;  // and an in-plane kick of a neighbour
    Simulation sim(p, none, wall, Zone{});
    const System& s = sim.system();
    EnergyWatch watch;
    const double e0 = mechanical_energy(sim);
    watch.see(e0);
    std::vector<double> energy;  // sampled every 0.5 d/u0
    const auto every = static_cast<std::int64_t>(std::llround(0.5 / p.dt));
    const std::int64_t steps = static_cast<std::int64_t>(std::llround(120 / p.dt));
    int crossings = 0;
    double z_prev = s.x(2, centre) - s.wall.anchor(2, centre);
    for (std::int64_t k = 0; k < steps; ++k) {
      sim.step();
      const double e = mechanical_energy(sim);
      watch.see(e);
      if (s.step % every == 0) energy.push_back(e);
      const double z = s.x(2, centre) - s.wall.anchor(2, centre);
      if (s.time < 40 && (z > 0) != (z_prev > 0)) ++crossings;
      z_prev = z;
    }
    INFO("largest energy rise " << watch.largest_rise << " of " << e0);
    CHECK(watch.largest_rise < 1e-12 * e0);
    CHECK(s.x.allFinite());
    // Back at the anchors, at rest.
    double off = 0;
    for (Eigen::Index q = 0; q < s.n_wall; ++q) off = std::max(off, (s.x.col(q) - s.wall.anchor.col(q)).norm());
    if (eta_p < 1) {
      // The z motion rings at omega: two zero crossings per period over the first 40 d/u0.
      const double omega = std::sqrt(p.kp / kMass - std::pow(eta_p / (2 * kMass), 2));
      CHECK(crossings == Approx(2 * 40 * omega / (2 * M_PI)).margin(1.5));
      // The late decay rate (t = 60 .. 120) of the total energy: eta_p / m, the slowest mode (the
      // in-plane kick's network modes decay faster, at (eta_p/k_p) omega_k^2 >= eta_p).
      const double rate = std::log(energy[119] / energy[239]) / 60;
      CHECK(rate == Approx(eta_p / kMass).epsilon(0.01));
      CHECK(off < 1e-5);  // exp(-0.1 * 120) = 6e-6 of the 0.16 d amplitude
    } else {
      CHECK(crossings <= 1);  // overdamped: it creeps back without ringing
      CHECK(off < 1e-12);
    }
  }
}
