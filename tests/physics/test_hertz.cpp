// The Hertz-Mindlin law (--normal hertz, --tangential mindlin; lib/dem/law_hertz_mindlin.hpp)
// against Hertz's closed-form collision, on the pair loop's vectors, in oblique collisions, and
// the law's declarations that the rest of demrun uses (docs/MODEL.md, "Contact law").
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <random>

#include "core/error.hpp"
#include "dem/law_hertz_mindlin.hpp"
#include "dem/laws.hpp"
#include "dem/simulation.hpp"
#include "../support/two_grains.hpp"

using namespace gj::dem;
using Eigen::Vector3d;

namespace {
constexpr double kPi = 3.14159265358979323846;

DemParams::Resolved hertz(double mu, std::optional<double> eta_n = std::nullopt, std::optional<double> dt = std::nullopt) {
  DemParams p;
  p.normal = "hertz";
  p.mu = mu;
  p.eta_n = eta_n;
  p.dt = dt;
  if (eta_n && *eta_n == 0) p.eta_t = 0.0;
  return p.resolve(false);
}

using gj::test::two_grains;

struct Outcome {
  double e_n, t_c, ke_before, ke_after;
};

// Grain 0 at the origin, grain 1 at impact parameter b, relative velocity (speed, 0, 0), spins
// w0 and w1; run until they part.
Outcome collide(const DemParams::Resolved& p, double b, double speed = 1.0, Vector3d w0 = Vector3d::Zero(),
                Vector3d w1 = Vector3d::Zero()) {
  const Vector3d g(speed, 0, 0);
  const Vector3d x1(std::sqrt(1 - b * b) + 1e-9 + 2 * p.dt * speed, b, 0);
  auto grains = two_grains(Vector3d::Zero(), 0.5 * g, x1, -0.5 * g);
  if (p.tangential != "none") {
    grains.angular_velocity = Eigen::Matrix3Xd(3, 2);
    grains.angular_velocity->col(0) = w0;
    grains.angular_velocity->col(1) = w1;
  }
  Simulation sim(p, grains, std::nullopt, Zone{});
  Outcome o{};
  o.ke_before = sim.grain_kinetic_energy();
  double t_on = -1, t_off = -1;
  Vector3d n_on = Vector3d::Zero();
  for (int k = 0; k < 2000000 && t_off < 0; ++k) {
    const Vector3d n_before = (sim.system().x.col(0) - sim.system().x.col(1)).normalized();
    sim.step();
    const bool touching = sim.system().contacts > 0;
    if (touching && t_on < 0) {
      t_on = sim.system().time - p.dt;
      n_on = n_before;
    }
    if (!touching && t_on >= 0) t_off = sim.system().time - p.dt;
  }
  REQUIRE(t_off >= 0);
  const auto& s = sim.system();
  const Vector3d n = (s.x.col(0) - s.x.col(1)).normalized();
  o.e_n = -(s.v.col(0) - s.v.col(1)).dot(n) / g.dot(n_on);
  o.t_c = t_off - t_on;
  o.ke_after = sim.grain_kinetic_energy();
  return o;
}

// Hertz's undamped collision, F = K delta^(3/2), K = k_n sqrt(R_eff), reduced mass m/2:
// delta_max = (5 m_eff v^2 / (4 K))^(2/5), t_c = (2 delta_max / v) sqrt(pi) Gamma(7/5)/Gamma(9/10).
double hertz_contact_time(double kn, double v) {
  const double K = kn * std::sqrt(0.25), m_eff = 0.5;
  const double delta_max = std::pow(5 * m_eff * v * v / (4 * K), 0.4);
  return 2 * delta_max / v * std::sqrt(kPi) * std::tgamma(1.4) / std::tgamma(0.9);
}
}  // namespace

TEST_CASE("Hertz: the undamped collision lasts Hertz's contact time and returns all the speed", "[physics][hertz]") {
  for (double v : {0.5, 1.0, 2.0}) {
    INFO("relative speed " << v);
    const double t_exact = hertz_contact_time(498, v);
    // The recorded t_c (at u0) and the law's own integration agree with the closed form.
    const auto law = contact_model(hertz(0.0, 0.0));
    const Collision c = law->collision(v);
    CHECK(c.e == Approx(1.0).epsilon(1e-6));
    CHECK(c.t_c == Approx(t_exact).epsilon(1e-6));
    if (v == 1.0) CHECK(hertz(0.0, 0.0).t_c == Approx(t_exact).epsilon(1e-6));
    // The engine, at dt = t_c / 2000: the time in contact to a step, the energy to 1e-5.
    const double dt = t_exact / 2000;
    const auto o = collide(hertz(0.0, 0.0, dt), 0.0, v);
    CHECK(o.t_c == Approx(t_exact).margin(2 * dt));
    CHECK(o.e_n == Approx(1.0).epsilon(1e-5));
  }
}

TEST_CASE("Hertz: a damped collision gives the e and t_c the law records, falling with the speed", "[physics][hertz]") {
  const auto p = hertz(0.0);
  REQUIRE(p.normal == "hertz");
  REQUIRE(!p.linear);
  REQUIRE(p.contact_speed == 1.0);
  const auto o = collide(hertz(0.0, std::nullopt, p.t_c / 2000), 0.0, 1.0);
  CHECK(o.e_n == Approx(p.e).epsilon(1e-4));
  CHECK(o.t_c == Approx(p.t_c).epsilon(1e-3));
  // Hertz's dashpot grows with sqrt(delta): a faster impact loses more of its speed.
  const auto fast = contact_model(p)->collision(2.0);
  CHECK(fast.e < p.e - 1e-3);
  CHECK(fast.t_c < p.t_c);  // and is shorter (t_c ~ v^(-1/5))
}

TEST_CASE("Hertz-Mindlin: oblique impacts with spin from 0 to 87 degrees never gain energy", "[physics][hertz][energy]") {
  for (double mu : {0.0, 0.2, 1.0})
    for (int deg = 0; deg < 90; deg += 3) {
      INFO("mu = " << mu << ", angle " << deg);
      const auto p = hertz(mu);
      CHECK(p.tangential == (mu > 0 ? "mindlin" : "none"));
      const auto o = collide(p, std::sin(deg * kPi / 180), 1.0, Vector3d(0, 0, 2.0), Vector3d(0, 1.0, -1.0));
      CHECK(o.ke_after <= o.ke_before * (1 + 1e-12));
    }
}

TEST_CASE("Hertz-Mindlin on the pair loop's vectors is bitwise the law on Eigen vectors", "[physics][hertz][kernels]") {
  using Law = ContactLaw<NormalHertz<false>, Mindlin>;
  const Law law{{498.0, 2.88}, {99.6, 1.44, 0.3}};
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1, 1);
  auto same = [](const Vector3d& a, const PairVec& b) {
    double s[3];
    store3(s, b);
    return std::memcmp(a.data(), s, sizeof s) == 0;
  };
  int slips = 0;
  for (int c = 0; c < 20000; ++c) {
    Vector3d r(0.9 + 0.09 * u(rng), 0.2 * u(rng), 0.2 * u(rng));
    const double r2 = r.squaredNorm();
    if (!(r2 < Law::range2)) continue;
    const Vector3d v(u(rng), u(rng), u(rng)), w(2 * u(rng), 2 * u(rng), 2 * u(rng));
    Vector3d spring(0.05 * u(rng), 0.05 * u(rng), 0.05 * u(rng));
    double in[12] = {r[0], r[1], r[2], v[0], v[1], v[2], w[0], w[1], w[2], spring[0], spring[1], spring[2]};
    PairVec sp = load3<PairVec>(in + 9);
    const auto a = law(r, r2, v, w, &spring, 0.002);
    const auto b = law(load3<PairVec>(in), r2, load3<PairVec>(in + 3), load3<PairVec>(in + 6), &sp, 0.002);
    REQUIRE(same(a.force, b.force));
    REQUIRE(same(a.torque, b.torque));
    REQUIRE(same(spring, sp));
    REQUIRE(a.overlap == b.overlap);
    const double f_n = a.force.dot(r / std::sqrt(r2));
    const Vector3d f_t = a.force - f_n * r / std::sqrt(r2);
    if (f_n > 0 && std::abs(f_t.norm() - 0.3 * f_n) < 1e-9 * f_n) ++slips;
  }
  CHECK(slips > 100);  // both regimes were met
}

TEST_CASE("the law registry: names, declarations and refusals", "[physics][hertz]") {
  const auto p = hertz(0.2);
  const auto law = contact_model(p);
  CHECK(law->normal() == "hertz");
  CHECK(law->tangential() == "mindlin");
  CHECK(law->history_size() == 3);
  CHECK(law->needs_spin());
  // The stiffest mode at the guard's limit sets the bound; at a smaller overlap it is softer.
  CHECK(law->mode(0.2).k > law->mode(0.05).k);
  CHECK(p.dt_overlap == 0.2);
  CHECK(p.dt == Approx(0.02 * kPi / std::sqrt(2 * law->mode(0.2).k - std::pow(law->mode(0.2).c, 2))).epsilon(1e-12));
  // The overlap that stores the speed v: (2/5) K delta^(5/2) = (m/2) v^2 / 2.
  const double d = law->overlap_for_speed(1e-4);
  CHECK(0.4 * 498 * 0.5 * std::pow(d, 2.5) == Approx(0.25 * 1e-8).epsilon(1e-12));
  // The registry's names, each once, in its order; a normal law's own friction.
  CHECK(normal_laws() == std::vector<std::string>{"hooke", "hertz"});
  CHECK(tangential_laws() == std::vector<std::string>{"none", "cundall-strack", "mindlin"});
  CHECK(default_tangential("hooke") == "cundall-strack");
  CHECK(default_tangential("hertz") == "mindlin");
  DemParams bad;
  bad.normal = "hooke";
  bad.tangential = "mindlin";
  CHECK_THROWS_AS(bad.resolve(false), gj::UsageError);
  DemParams e;
  e.normal = "hertz";
  e.e = 0.7;
  CHECK_THROWS_AS(e.resolve(false), gj::UsageError);
  // Hooke resolves as it always did: no record keys of the Hertz law.
  const auto hooke = DemParams{}.resolve(false);
  CHECK(hooke.linear);
  CHECK(hooke.dt_rule == "0.02 t_c");
  CHECK(!as_parameters(hooke).has("normal"));
  CHECK(!as_parameters(hooke).has("dt_overlap"));
}
