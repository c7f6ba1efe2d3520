// Binary collisions and single particles against analytic results (docs/MODEL.md, "Contact law",
// "Time integration"). Tolerances are stated next to each check with the reason.
#include <catch2/catch.hpp>

#include <cmath>
#include <vector>

#include "dem/simulation.hpp"
#include "../support/two_grains.hpp"

using namespace gj::dem;
using Eigen::Vector3d;

namespace {
constexpr double kPi = 3.14159265358979323846;

DemParams::Resolved params(double mu = 0.0, std::optional<double> dt = std::nullopt,
                           Integrator integ = Integrator::ab2, std::optional<double> eta_n = std::nullopt,
                           bool clip = false) {
  DemParams p;
  p.mu = mu;
  p.dt = dt;
  p.integrator = integ;
  p.eta_n = eta_n;
  p.clip = clip;
  if (eta_n && *eta_n == 0) p.eta_t = 0.0;
  return p.resolve(false);
}

using gj::test::two_grains;

struct Collision {
  double e_n;          // -g_n after / g_n before
  double t_c;          // time in contact, its ends interpolated between steps
  Vector3d impulse;    // on grain 0
  Vector3d w0, w1;     // spins after
  Vector3d v0, v1;
  Vector3d l_before, l_after;  // angular momentum of the relative motion, (x0 - x1) x (v0 - v1)
  double ke_before, ke_after;
};

// The analytic damped linear oscillator of a head-on contact (docs/MODEL.md, "Contact law"),
// written here from k_n, eta_n and the reduced mass m/2, not taken from the code:
//   m_eff delta'' = -k_n delta - eta_n delta',  gamma = eta_n / (2 m_eff),
//   t_c = pi / sqrt(k_n/m_eff - gamma^2),  e = exp(-gamma t_c).
struct Oscillator {
  double e, t_c;
};
Oscillator analytic_head_on(double kn, double eta_n) {
  const double m_eff = 0.5;
  const double gamma = eta_n / (2 * m_eff);
  const double t_c = kPi / std::sqrt(kn / m_eff - gamma * gamma);
  return {std::exp(-gamma * t_c), t_c};
}

// Grain 0 at the origin moving +x, grain 1 ahead of it at impact parameter b (in d) moving -x:
// relative velocity (1, u_t, 0) (on 0 minus on 1). Runs until they separate, and two steps more
// (AB2's next step still applies -1/2 dt of the last contact acceleration).
Collision collide(const DemParams::Resolved& p, double b, double u_t = 0.0) {
  const Vector3d g(1, u_t, 0);
  const Vector3d x1(std::sqrt(1 - b * b) + 1e-9 + 2 * p.dt, b, 0);
  Simulation sim(p, two_grains(Vector3d::Zero(), 0.5 * g, x1, -0.5 * g), std::nullopt, Zone{});
  Collision c{};
  c.ke_before = sim.grain_kinetic_energy();
  auto rel_l = [&] {
    const auto& s = sim.system();
    return Vector3d((s.x.col(0) - s.x.col(1)).cross(s.v.col(0) - s.v.col(1)));
  };
  c.l_before = rel_l();
  const Vector3d p0 = sim.system().v.col(0);
  auto overlap = [&] { return 1.0 - (sim.system().x.col(0) - sim.system().x.col(1)).norm(); };
  double t_on = -1, t_off = -1;
  Vector3d n_on = Vector3d::Zero();
  const int max_steps = static_cast<int>(50 * p.t_c / p.dt) + 100;
  for (int k = 0; k < max_steps && t_off < 0; ++k) {
    const Vector3d n_before = (sim.system().x.col(0) - sim.system().x.col(1)).normalized();
    const double d0 = overlap(), t0 = sim.system().time;
    sim.step();
    const double d1 = overlap();
    // The overlap's sign changes, interpolated linearly within the step: the contact's ends
    // to O(dt^2), not to a whole step.
    if (t_on < 0 && d0 <= 0 && d1 > 0) {
      t_on = t0 + p.dt * (-d0) / (d1 - d0);
      n_on = n_before;
    }
    if (t_on >= 0 && d0 > 0 && d1 <= 0) t_off = t0 + p.dt * d0 / (d0 - d1);
  }
  REQUIRE(t_on >= 0);
  REQUIRE(t_off >= 0);
  sim.step();
  sim.step();
  REQUIRE(sim.system().contacts == 0);
  const auto& s = sim.system();
  const Vector3d n = (s.x.col(0) - s.x.col(1)).normalized();
  c.e_n = -(s.v.col(0) - s.v.col(1)).dot(n) / g.dot(n_on);
  c.t_c = t_off - t_on;
  c.impulse = s.v.col(0) - p0;
  c.v0 = s.v.col(0);
  c.v1 = s.v.col(1);
  if (s.has_spin) {
    c.w0 = s.w.col(0);
    c.w1 = s.w.col(1);
  }
  c.l_after = rel_l();
  c.ke_after = sim.grain_kinetic_energy();
  return c;
}
}  // namespace

TEST_CASE("default contact law: e = 0.75 and t_c = 0.10 d/u0 (analytic, m_eff = m/2)", "[physics][collision]") {
  const auto p = params();
  CHECK(p.e == Approx(0.75).margin(5e-4));
  CHECK(p.t_c == Approx(0.10).margin(5e-4));
  CHECK(restitution(p.kn, eta_for_restitution(p.kn, 0.6)) == Approx(0.6).epsilon(1e-12));
}

TEST_CASE("head-on collision reproduces the analytic e and t_c, extrapolated in dt", "[physics][collision]") {
  const auto ref = params();
  REQUIRE(ref.kn == 498.0);  // docs/MODEL.md's defaults, the inputs of the analytic formulas
  REQUIRE(ref.eta_n == 2.88);
  const auto exact = analytic_head_on(ref.kn, ref.eta_n);
  std::vector<double> e, tc;
  const std::vector<double> fracs = {0.02, 0.01, 0.005};
  for (double frac : fracs) {
    const auto c = collide(params(0.0, frac * exact.t_c), 0.0);
    e.push_back(c.e_n);
    tc.push_back(c.t_c);
  }
  // Richardson: e(h) = e0 + a h + b h^2 (the first-order part from the kinks where the contact
  // starts and ends within a step): the halvings give e0 to O(h^3).
  auto extrapolate = [](const std::vector<double>& y) {
    const double r1 = 2 * y[1] - y[0], r2 = 2 * y[2] - y[1];
    return (4 * r2 - r1) / 3;
  };
  const double e0 = extrapolate(e), tc0 = extrapolate(tc);
  INFO("analytic e = " << exact.e << ", t_c = " << exact.t_c);
  INFO("e at dt/t_c = 0.02, 0.01, 0.005: " << e[0] << " " << e[1] << " " << e[2] << " -> " << e0);
  INFO("t_c at dt/t_c = 0.02, 0.01, 0.005: " << tc[0] << " " << tc[1] << " " << tc[2] << " -> " << tc0);
  // (measured: e0 within 4e-5 of the analytic e, t_c within 3e-6 of t_c; a dashpot 5 % off moves
  // e by 0.013 and t_c by 4e-4 of itself)
  CHECK(e0 == Approx(exact.e).margin(2e-4));
  CHECK(tc0 == Approx(exact.t_c).margin(1e-4 * exact.t_c));
  // Each step size alone: the interpolated contact time within a fifth of a step (measured:
  // 0.09, 0.04 and 0.02 of a step, shrinking as dt^2).
  for (std::size_t k = 0; k < fracs.size(); ++k) CHECK(std::abs(tc[k] - exact.t_c) < 0.2 * fracs[k] * exact.t_c);
}

TEST_CASE("frictionless oblique impacts: normal restitution as head-on, angular momentum kept", "[physics][collision]") {
  // At mu = 0 the force is central: the relative motion keeps its angular momentum (x0 - x1) x g
  // (AB2 keeps it to 3e-9 here), and the normal motion is the head-on
  // oscillator, perturbed only by the centrifugal term g_t^2/d against k_n delta/m_eff (1e-4
  // of it at g_t = 0.1 u0).
  const auto ref = params();
  const auto exact = analytic_head_on(ref.kn, ref.eta_n);
  const auto head_on = collide(params(0.0, 0.005 * exact.t_c), 0.0);
  for (double b : {0.05, 0.1}) {
    const auto c = collide(params(0.0, 0.005 * exact.t_c), b);
    INFO("b = " << b << ": e_n = " << c.e_n << " (head-on " << head_on.e_n << "), L " << c.l_before.z() << " -> "
                << c.l_after.z() << " (change " << c.l_after.z() - c.l_before.z() << ")");
    CHECK(c.e_n == Approx(head_on.e_n).margin(5e-5));  // (measured: 3e-6 and 1.1e-5, as b^2)
    CHECK(std::abs(c.l_after.z() - c.l_before.z()) < 1e-7 * std::abs(c.l_before.z()));  // (measured 3e-9)
    CHECK(c.l_after.head<2>().norm() < 1e-15);
  }
}

TEST_CASE("sliding oblique collision: tangential impulse = mu x normal impulse, spin from the torque", "[physics][collision]") {
  // Clipped normal force, so that F_n >= 0 throughout and the Coulomb bound mu F_n applies to the
  // whole normal impulse; the tangential velocity (2 u0, against a loss of about 7 mu J_n = 1.2)
  // keeps the contact sliding to the end. Impulses are summed in the contact's own frame.
  const double mu = 0.2;
  const auto p = params(mu, std::nullopt, Integrator::ab2, std::nullopt, true);
  const Vector3d g(1, 2, 0);
  Simulation sim(p, two_grains(Vector3d::Zero(), 0.5 * g, Vector3d(1.0 - 1e-9, 0, 0), -0.5 * g), std::nullopt, Zone{});
  double jn = 0, jt = 0;
  Vector3d ang = Vector3d::Zero();  // integral of the torque on grain 0
  Vector3d first = Vector3d::Zero(), last = Vector3d::Zero();
  auto accumulate = [&] {
    const auto& s = sim.system();
    if (s.contacts == 0) return;
    const Vector3d n = (s.x.col(0) - s.x.col(1)).normalized();
    const Vector3d f = s.pair_force.col(0).head<3>();
    jn += f.dot(n) * p.dt;
    jt += (f - f.dot(n) * n).norm() * p.dt;
    ang += s.pair_torque.col(0).head<3>() * p.dt;
    if (first.isZero()) first = s.pair_torque.col(0).head<3>();
    last = s.pair_torque.col(0).head<3>();
  };
  const Vector3d w_start = sim.system().w.col(0);
  // AB2 uses the force of step k to advance from k: sum the force of every step before the last.
  accumulate();
  int steps = 0;
  while (steps < 100000) {
    sim.step();
    ++steps;
    if (sim.system().contacts == 0) break;
    accumulate();
  }
  REQUIRE(jn > 0.5);
  CHECK(jt == Approx(mu * jn).epsilon(1e-9));  // every step slides: |F_t| = mu F_n exactly
  const auto& s = sim.system();
  // Spin: w = integral of the torque / I, the same on both grains. AB2's weights telescope to
  // sum(tau) dt + (dt/2)(tau_last - tau_first) (its Euler start and its last step): exactly that.
  // I = (2/5) m (d/2)^2 of a solid sphere, written here rather than taken from the code.
  const double inertia = 0.4 * 1.0 * 0.25;
  const Vector3d ab2 = (ang + 0.5 * p.dt * (last - first)) / inertia;
  CHECK((s.w.col(0) - w_start - ab2).norm() < 1e-9 * ab2.norm());
  CHECK((s.w.col(1) - s.w.col(0)).norm() < 1e-12);
  // Torque direction: -(d/2) n x F_t with F_t opposing the slip (+y): w_z < 0 for both grains.
  CHECK(s.w(2, 0) < 0);
  CHECK(sim.grain_kinetic_energy() < 0.5 * 0.25 * g.squaredNorm() * 2);
}

TEST_CASE("sticking contact: the tangential velocity follows the Cundall-Strack oscillator", "[physics][collision]") {
  // With mu large the contact sticks; for a fixed contact normal the tangential relative
  // velocity obeys m_t g_t'' = -k_t g_t - eta_t g_t' with m_t = (m/2) / (1 + m d^2 / (4 I)) = m/7:
  // g_t(t) = u e^{-gamma t} (cos w t - (gamma/w) sin w t), gamma = eta_t/(2 m_t), w^2 = k_t/m_t - gamma^2.
  // The normal approach is slow (0.01 u0) so that the contact normal turns by only g_n t / d.
  DemParams dp;
  dp.mu = 10;
  dp.dt = 1e-4;
  const auto p = dp.resolve(false);
  const double u = 1e-5;
  const Vector3d g(0.01, u, 0);
  Simulation sim(p, two_grains(Vector3d::Zero(), 0.5 * g, Vector3d(1.0 - 1e-9, 0, 0), -0.5 * g), std::nullopt, Zone{});
  const double mt = 1.0 / 7.0, gamma = p.eta_t / (2 * mt), w = std::sqrt(p.kt / mt - gamma * gamma);
  for (double t_check : {0.2 * p.t_c, 0.5 * p.t_c, 0.9 * p.t_c}) {
    while (sim.system().time < t_check - 1e-12) sim.step();
    const auto& s = sim.system();
    const Vector3d n = (s.x.col(0) - s.x.col(1)).normalized();
    const Vector3d gv = s.v.col(0) - s.v.col(1);
    const Vector3d gt = gv - gv.dot(n) * n - 0.5 * (s.w.col(0) + s.w.col(1)).cross(n);
    const double t = s.time;
    const double predicted = u * std::exp(-gamma * t) * (std::cos(w * t) - gamma / w * std::sin(w * t));
    INFO("t = " << t);
    // 0.3 % of u: the normal turns by g_n t ~ 1e-3 rad, and dt = 1e-3 t_c.
    CHECK(gt.y() == Approx(predicted).margin(3e-3 * u));
  }
}

TEST_CASE("oblique impacts from 0 to 89 degrees never gain kinetic energy", "[physics][collision][energy]") {
  for (double mu : {0.0, 0.2, 1.0})
    for (int deg = 0; deg < 90; deg += 3) {
      const auto c = collide(params(mu), std::sin(deg * kPi / 180));
      INFO("grain-grain, mu = " << mu << ", angle " << deg);
      CHECK(c.ke_after <= c.ke_before * (1 + 1e-12));
    }
}

TEST_CASE("a free grain moves ballistically, under gravity with AB2's O(dt^2) start", "[physics][integrator]") {
  for (auto integ : {Integrator::ab2, Integrator::vv}) {
    gj::ParticleSet g;
    g.resize(1);
    g.position.col(0) = Vector3d(0.3, -0.2, 7);
    g.velocity.col(0) = Vector3d(0.1, 0.25, -1);
    Simulation sim(params(0.2, 0.002, integ), g, std::nullopt, Zone{});
    for (int k = 0; k < 5000; ++k) sim.step();
    const Vector3d exact = Vector3d(0.3, -0.2, 7) + sim.system().time * Vector3d(0.1, 0.25, -1);
    CHECK((sim.system().x.col(0) - exact).norm() < 1e-12);
    CHECK(sim.system().v.col(0) == Vector3d(0.1, 0.25, -1));

    DemParams dp;
    dp.dt = 0.002;
    dp.integrator = integ;
    dp.gravity = Vector3d(0, 0, -1);
    Simulation fall(dp.resolve(false), g, std::nullopt, Zone{});
    for (int k = 0; k < 5000; ++k) fall.step();
    const double t = fall.system().time;
    const Vector3d ex = Vector3d(0.3, -0.2, 7) + t * Vector3d(0.1, 0.25, -1) + 0.5 * t * t * Vector3d(0, 0, -1);
    CHECK((fall.system().x.col(0) - ex).norm() <= 0.002 * 0.002 * 1.0001);  // g dt^2 / 2 per start
  }
}

TEST_CASE("momentum is conserved to round-off in a cluster of colliding frictional grains", "[physics][conservation]") {
  gj::ParticleSet g;
  const int n = 27;
  g.resize(n);
  for (int i = 0; i < n; ++i) {
    g.position.col(i) = Vector3d(1.02 * (i % 3), 1.02 * (i / 3 % 3), 1.02 * (i / 9));
    g.velocity.col(i) = Vector3d(std::sin(1.3 * i), std::cos(2.1 * i), std::sin(0.7 * i + 1));
  }
  Simulation sim(params(0.5), g, std::nullopt, Zone{});
  const Vector3d p0 = sim.grain_momentum();
  std::int64_t touched = 0;
  for (int k = 0; k < 3000; ++k) {
    sim.step();
    touched += sim.system().contacts;
  }
  REQUIRE(touched > 100);
  CHECK((sim.grain_momentum() - p0).norm() < 1e-12 * n);
}

TEST_CASE("elastic collision (no dashpots) conserves energy, to second order in dt", "[physics][energy][integrator]") {
  for (auto integ : {Integrator::ab2, Integrator::vv}) {
    std::vector<double> err;
    const auto ref = params(0.0, std::nullopt, integ, 0.0);
    for (double frac : {0.02, 0.01, 0.005}) {
      const auto c = collide(params(0.0, frac * ref.t_c, integ, 0.0), 0.3);
      err.push_back(std::abs(c.ke_after / c.ke_before - 1));
    }
    INFO("integrator " << to_string(integ) << ": energy errors " << err[0] << " " << err[1] << " " << err[2]);
    CHECK(err[2] < 2e-3);
    CHECK(err[1] < err[0]);
    CHECK(err[2] < err[1]);
  }
}

TEST_CASE("AB2 and velocity Verlet converge with order 2 on a harmonic oscillator", "[physics][integrator]") {
  // One wall particle on its tether (k_p, no dashpot, no links) is a harmonic oscillator:
  // x(t) = A sin(w t) for a kick v0 = A w, w = sqrt(k_p/m).
  for (auto integ : {Integrator::ab2, Integrator::vv}) {
    std::vector<double> err;
    for (double dt : {0.01, 0.005, 0.0025}) {
      DemParams dp;
      dp.dt = dt;
      dp.integrator = integ;
      dp.eta_p = 0.0;
      const auto p = dp.resolve(true);
      gj::Wall wall;
      wall.anchor = Eigen::Matrix3Xd::Zero(3, 1);
      wall.velocity = Eigen::Matrix3Xd::Zero(3, 1);
      wall.velocity(2, 0) = 0.1;
      gj::ParticleSet far;
      far.resize(1);
      far.position.col(0) = Vector3d(50, 0, 50);
      Simulation sim(p, far, wall, Zone{});
      const double w = std::sqrt(p.kp);
      const int steps = static_cast<int>(std::lround(5.0 / dt));
      for (int k = 0; k < steps; ++k) sim.step();
      err.push_back(std::abs(sim.system().x(2, 1) - 0.1 / w * std::sin(w * sim.system().time)));
    }
    const double order1 = std::log2(err[0] / err[1]), order2 = std::log2(err[1] / err[2]);
    INFO(to_string(integ) << ": errors " << err[0] << " " << err[1] << " " << err[2] << ", orders " << order1 << " " << order2);
    CHECK(order1 == Approx(2).margin(0.25));
    CHECK(order2 == Approx(2).margin(0.25));
  }
}

TEST_CASE("the time step is refused above the stability bound, which is where the scheme blows up", "[physics][integrator]") {
  for (auto integ : {Integrator::ab2, Integrator::vv}) {
    const auto p = params(0.0, std::nullopt, integ);
    DemParams dp;
    dp.integrator = integ;
    dp.dt = p.dt_max * 1.01;
    CHECK_THROWS_WITH(dp.resolve(false), Catch::Contains("exceeds the stable limit"));
    // At the bound, one damped contact mode is stable; well above it, it grows.
    CHECK(amplification(integ, 2 * p.kn, 2 * p.eta_n, 0.999 * stable_dt(integ, 2 * p.kn, 2 * p.eta_n)) <= 1 + 1e-4);
    CHECK(amplification(integ, 2 * p.kn, 2 * p.eta_n, 1.5 * stable_dt(integ, 2 * p.kn, 2 * p.eta_n)) > 1 + 1e-4);
  }
}
