// Hard cases stay numerically stable (the quick ones): each run asserts bounded overlap,
// no NaN, kinetic energy that never exceeds what the jet brought in (nothing drives the system),
// and conservation of grains (in flight + scattered = N, each scattered once).
#include <catch2/catch.hpp>

#include <cmath>
#include <set>

#include "dem/simulation.hpp"
#include "scene/jet.hpp"
#include "scene/wall.hpp"

using namespace gj::dem;
using Eigen::Vector3d;

namespace {

struct Scene {
  double fill = 0.9, speed = 1.0, diameter = 4.0, length = 16.0, target = 9.0;
  Vector3d offset = Vector3d::Zero();
  std::int64_t count = 0;  // > 0: a jet of exactly this many grains
};

struct Outcome {
  double max_overlap = 0, max_energy_ratio = 0;
  bool finite = true;
  Eigen::Index n = 0, in_flight = 0, scattered = 0, unique_scattered = 0;
  double t_end = 0;
  std::int64_t unlisted_contacts = 0;  // pairs closer than d missing from the pair list
};

// Runs grains onto a target of diameter `target` until t_end or until none is in flight.
// check_list: at every step, every pair closer than d (grain-grain, grain-wall) must be in the
// pair list (brute force over all pairs; small scenes only).
Outcome run_set(const gj::ParticleSet& jet, double target, DemParams dp, double t_end, bool check_list = false) {
  gj::scene::WallSpec ws;
  ws.diameter = target;
  const gj::Wall wall = gj::scene::build_wall(ws);
  Simulation sim(dp.resolve(true), jet, wall, Zone{target / 2 + 5, -5});
  const double e0 = sim.grain_kinetic_energy();
  Outcome o;
  o.n = jet.size();
  std::set<std::int64_t> ids;
  while (sim.system().time < t_end && sim.in_flight() > 0) {
    sim.step();
    for (const auto& r : sim.take_scattered()) {
      ids.insert(r.id);
      ++o.scattered;
    }
    const auto& s = sim.system();
    o.max_overlap = std::max(o.max_overlap, s.max_overlap);
    if (s.step % 25 == 0) {
      o.finite = o.finite && s.x.allFinite() && s.v.allFinite();
      const double e = sim.grain_kinetic_energy() + sim.wall_kinetic_energy();
      if (e0 > 0) o.max_energy_ratio = std::max(o.max_energy_ratio, e / e0);
    }
    if (check_list) {
      std::set<std::pair<std::int32_t, std::int32_t>> listed;
      for (Eigen::Index i = 0; i < s.n_grains; ++i)
        for (auto k = s.list.start[i]; k < s.list.start[i + 1]; ++k) listed.insert({static_cast<std::int32_t>(i), s.list.partner[k]});
      for (Eigen::Index i = 0; i < s.n_grains; ++i) {
        if (!s.active[i]) continue;
        for (Eigen::Index j = i + 1; j < s.size(); ++j)
          if (s.active[j] && (s.x.col(i) - s.x.col(j)).squaredNorm() < kDiameter * kDiameter &&
              !listed.count({static_cast<std::int32_t>(i), static_cast<std::int32_t>(j)}))
            ++o.unlisted_contacts;
      }
    }
  }
  o.in_flight = sim.in_flight();
  o.unique_scattered = static_cast<Eigen::Index>(ids.size());
  o.t_end = sim.system().time;
  return o;
}

Outcome run(const Scene& sc, DemParams dp, double t_end) {
  gj::scene::JetSpec js;
  js.diameter = sc.diameter;
  if (sc.count > 0) js.count = sc.count; else js.length = sc.length;
  js.fill = sc.fill;
  js.speed = sc.speed;
  js.seed = 3;
  auto jet = gj::scene::build_jet(js).grains;
  jet.position.colwise() += sc.offset;
  return run_set(jet, sc.target, dp, t_end);
}

void check_sane(const Outcome& o, double energy_tolerance = 1e-9) {
  CHECK(o.finite);
  CHECK(o.max_overlap < 0.2);
  CHECK(o.max_energy_ratio <= 1 + energy_tolerance);
  CHECK(o.scattered == o.unique_scattered);
  CHECK(o.in_flight + o.scattered == o.n);
}

DemParams with(double mu, std::optional<double> e = std::nullopt) {
  DemParams p;
  p.mu = mu;
  p.e = e;
  return p;
}

}  // namespace

TEST_CASE("the densest jet (fill 0.9) with strong friction and without", "[stability]") {
  for (double mu : {1.0, 0.0}) {
    INFO("mu = " << mu);
    const auto o = run(Scene{}, with(mu), 40);
    check_sane(o);
    CHECK(o.scattered > o.n / 2);
  }
}

TEST_CASE("strong dissipation (e = 0.1) and the elastic limit (e = 1, no grain dashpots)", "[stability]") {
  check_sane(run(Scene{}, with(0.2, 0.1), 40));
  DemParams elastic = with(0.2, 1.0);
  elastic.eta_t = 0.0;
  elastic.eta_p = 5 * 2.88;  // the wall keeps its dashpots
  // AB2 gains up to ~1e-4 of a contact's energy per step on an undamped contact (the bound's
  // tolerance); over the whole run the total stays within 1 % of what the jet brought.
  const auto o = run(Scene{}, elastic, 40);
  INFO("largest energy ratio " << o.max_energy_ratio);
  check_sane(o, 1e-2);
}

TEST_CASE("a fast impact (4 u0) stays bounded, a much faster one is stopped by the overlap guard", "[stability]") {
  Scene fast;
  fast.speed = 4;
  const auto o = run(fast, with(0.2), 12);
  check_sane(o);
  CHECK(o.max_overlap > 0.08);  // it really was a hard impact (about 4/omega0 = 0.13 d)
  Scene faster;
  faster.speed = 9;
  CHECK_THROWS_WITH(run(faster, with(0.2), 5), Catch::Contains("above the limit 0.2 d"));
}

TEST_CASE("time steps from 0.005 t_c up to the stability bound stay stable", "[stability]") {
  for (const auto integ : {Integrator::ab2, Integrator::vv}) {
    DemParams base = with(0.2);
    base.integrator = integ;
    const auto bound = base.resolve(true);
    for (double dt : {0.005 * bound.t_c, 0.02 * bound.t_c, 0.5 * bound.dt_max, 0.99 * bound.dt_max}) {
      DemParams p = base;
      p.dt = dt;
      INFO(to_string(integ) << ": dt = " << dt << " (bound " << bound.dt_max << ")");
      // A jet long enough to pile up on the target (velocity Verlet at its linear bound, 0.29 t_c,
      // tripped the overlap guard on such a jet: its bound now limits the amplitude growth).
      check_sane(run(Scene{.length = 20}, p, 25));
    }
  }
}

TEST_CASE("a jet of one grain, and a jet that misses the target", "[stability]") {
  Scene one;
  one.count = 1;
  const auto a = run(one, with(0.2), 60);
  check_sane(a);
  CHECK(a.n == 1);

  Scene miss;
  miss.offset = Vector3d(7, 0, 0);  // grains at 5 < r < 9 pass the target rim (4.5) inside the zone (9.5)
  const auto b = run(miss, with(0.2), 200);
  check_sane(b);
  CHECK(b.in_flight == 0);  // every grain fell past the target and scattered below z = -5
  CHECK(b.t_end < 200);      // so the run ended by itself
}

TEST_CASE("grains exactly on cell faces and on the far edge of the box", "[stability]") {
  // The cell list's box starts at the lowest active coordinate and its cells are d + skin wide;
  // with skin 0.25 (cells 1.25 d, exact in binary) and a square slab spanning [-6.25, 6.25]^2,
  // wider than the target, every grain of a 1.25-spaced slab lies exactly on cell faces in x and
  // y (they keep them while the slab falls) and the last row on the far face of the box; in a
  // 1-spaced slab every neighbour is at exactly r = d (not a contact) and every fifth row is on
  // a face. Both fall onto a 5 d target: the rim lets the outer grains past.
  for (const double spacing : {1.25, 1.0}) {
    INFO("spacing " << spacing);
    const int per_row = static_cast<int>(12.5 / spacing + 1e-9) + 1;
    gj::ParticleSet slab;
    slab.resize(2 * per_row * per_row);
    Eigen::Index k = 0;
    for (int layer = 0; layer < 2; ++layer)
      for (int a = 0; a < per_row; ++a)
        for (int b = 0; b < per_row; ++b, ++k) {
          slab.position.col(k) = Vector3d(-6.25 + spacing * a, -6.25 + spacing * b, 0.75 + 1.25 * layer);
          slab.velocity.col(k) = Vector3d(0, 0, -1);
        }
    slab.angular_velocity = Eigen::Matrix3Xd::Zero(3, slab.size());
    if (spacing == 1.25) CHECK(slab.position.row(0).maxCoeff() == 6.25);  // exactly on the box's far face
    DemParams p = with(0.2);
    p.skin = 0.25;
    const auto o = run_set(slab, 5, p, 30, true);
    check_sane(o);
    CHECK(o.unlisted_contacts == 0);
    CHECK(o.scattered > o.n / 2);  // most grains pass the rim or are thrown off
  }
}

// Hertz-Mindlin (--normal hertz): the same hard cases on the law whose stiffness grows with the
// overlap, its dt bound taken at the overlap guard's limit (docs/MODEL.md, "Contact law").
namespace {
DemParams hertz(double mu) {
  DemParams p = with(mu);
  p.normal = "hertz";
  return p;
}
}  // namespace

TEST_CASE("Hertz-Mindlin: the densest jet with strong friction and without", "[stability][hertz]") {
  for (double mu : {1.0, 0.0}) {
    INFO("mu = " << mu);
    const auto o = run(Scene{}, hertz(mu), 40);
    check_sane(o);
    CHECK(o.scattered > o.n / 2);
  }
}

TEST_CASE("Hertz-Mindlin: a fast impact (2 u0) stays bounded, a faster one is stopped by the guard", "[stability][hertz]") {
  // (Hertz with the same k_n is softer than Hooke: a pair at 2 u0 reaches 0.16 d, at 4 u0 0.28 d.)
  Scene fast;
  fast.speed = 2;
  const auto o = run(fast, hertz(0.2), 12);
  check_sane(o);
  CHECK(o.max_overlap > 0.1);  // it really was a hard impact
  Scene faster;
  faster.speed = 4;
  CHECK_THROWS_WITH(run(faster, hertz(0.2), 5), Catch::Contains("above the limit 0.2 d"));
}

TEST_CASE("Hertz-Mindlin: time steps up to the stability bound stay stable, above it refused", "[stability][hertz]") {
  for (const auto integ : {Integrator::ab2, Integrator::vv}) {
    DemParams base = hertz(0.2);
    base.integrator = integ;
    const auto bound = base.resolve(true);
    CHECK(bound.dt_rule == "0.02 t_mode");
    for (double dt : {bound.dt, 0.5 * bound.dt_max, 0.99 * bound.dt_max}) {
      DemParams p = base;
      p.dt = dt;
      INFO(to_string(integ) << ": dt = " << dt << " (bound " << bound.dt_max << ")");
      check_sane(run(Scene{.length = 20}, p, 25));
    }
    DemParams above = base;
    above.dt = 1.01 * bound.dt_max;
    CHECK_THROWS_WITH(above.resolve(true), Catch::Contains("exceeds the stable limit"));
  }
}
