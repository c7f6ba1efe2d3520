// The dormant crystal (lib/dem/dormant.hpp/.cpp): the undisturbed incoming jet is moved rigidly
// instead of computed. These tests show what it changes: nothing where nothing disturbs the
// crystal (bitwise), less than its tolerance allows right after an impact (at 1e-8), and no
// observable beyond statistical error over a whole run (at the default tolerance); that a wake
// leaves no woken grain overlapping an awake one by more than the tolerance allows; and that
// grains that touch or feel a force never sleep.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>

#include "analysis/scatter.hpp"
#include "dem/simulation.hpp"
#include "scene/jet.hpp"
#include "scene/wall.hpp"

using namespace gj::dem;

namespace {

DemParams::Resolved params(double wake_tol, bool wall, Integrator integ = Integrator::ab2) {
  DemParams p;
  p.mu = 0.2;
  p.wake_tol = wake_tol;
  p.integrator = integ;
  return p.resolve(wall);
}

gj::ParticleSet jet(double diameter, double length, std::uint64_t seed) {
  gj::scene::JetSpec js;
  js.diameter = diameter;
  js.length = length;
  js.seed = seed;
  return gj::scene::build_jet(js).grains;
}

gj::Wall target(double diameter) {
  gj::scene::WallSpec ws;
  ws.diameter = diameter;
  return gj::scene::build_wall(ws);
}

// scatter's own statistics (lib/analysis/scatter.hpp) of the grains a run scattered.
gj::analysis::ScatterResult scattering(const std::vector<ScatterRecord>& recs) {
  gj::analysis::ScatterSample sample;
  sample.position.resize(3, static_cast<Eigen::Index>(recs.size()));
  sample.velocity.resize(3, static_cast<Eigen::Index>(recs.size()));
  for (std::size_t m = 0; m < recs.size(); ++m) {
    sample.position.col(static_cast<Eigen::Index>(m)) = recs[m].position;
    sample.velocity.col(static_cast<Eigen::Index>(m)) = recs[m].velocity;
  }
  return gj::analysis::analyse_scatter({sample}, 18);
}

}  // namespace

TEST_CASE("a jet in free flight sleeps and moves bitwise as if every grain were computed", "[physics][dormant]") {
  auto grains = jet(5, 20, 3);
  // Straight down, its lowest grains cross the zone floor; flying obliquely (0.6, 0, -0.8) u0,
  // grains also leave through the side (the dormant grains' exit time is predicted, not checked
  // each step: dormant.cpp). Until then the dormant grains' steps are only counted, and
  // applied whenever the positions are read (DormantCrystal::sync).
  for (const bool oblique : {false, true})
  for (const auto integ : {Integrator::ab2, Integrator::vv}) {
    INFO("integrator " << to_string(integ) << (oblique ? ", oblique" : ""));
    if (oblique) grains.velocity.colwise() = Eigen::Vector3d(0.6, 0, -0.8);
    // No target: nothing disturbs the crystal.
    const Zone zone = oblique ? Zone{4, -3} : Zone{100, -3};
    Simulation computed(params(0, false, integ), grains, std::nullopt, zone);
    Simulation rigid(params(1e-8, false, integ), grains, std::nullopt, zone);
    CHECK(computed.dormant_count() == 0);
    CHECK(rigid.dormant_count() == grains.size());
    std::vector<ScatterRecord> a, b;
    for (int k = 0; k < 3000; ++k) {
      computed.step();
      rigid.step();
      for (auto& r : computed.take_scattered()) a.push_back(r);
      for (auto& r : rigid.take_scattered()) b.push_back(r);
      // Dormant grains move only when their positions are read: read them now and then
      if (k % 701 == 350) CHECK(computed.system().x == rigid.system().x);
    }
    REQUIRE(a.size() > 10);  // some grains have left through the floor (or the side)
    if (oblique) CHECK(std::any_of(a.begin(), a.end(), [](const ScatterRecord& r) { return r.position.z() > -3; }));
    REQUIRE(a.size() == b.size());
    for (std::size_t m = 0; m < a.size(); ++m) {
      CHECK(a[m].id == b[m].id);
      CHECK(a[m].time == b[m].time);
    }
    CHECK(computed.system().contacts == 0);
    CHECK(computed.system().x == rigid.system().x);
    CHECK(computed.system().v == rigid.system().v);
    CHECK(rigid.dormant_count() == rigid.in_flight());
  }
}

TEST_CASE("after an impact the dormant crystal changes the run by less than its tolerance", "[physics][dormant]") {
  const auto grains = jet(5, 30, 5);
  const auto wall = target(11);
  Simulation computed(params(0, true), grains, wall, Zone{10.5, -5});
  Simulation rigid(params(1e-8, true), grains, wall, Zone{10.5, -5});
  const auto n = grains.size();
  CHECK(rigid.dormant_count() > n / 2);  // all but the grains near the target at the start
  // Until t = 6 the disturbance runs up the crystal and wakes it in stages; before chaos in
  // the flow amplifies differences, the runs differ by far less than a grain diameter: the neglected
  // forces are those of velocity deviations below 1e-8 u0. (At the default 1e-4 the same
  // comparison gives 6e-3 d and 0.045 u0: collisions in the flow amplify any difference, so
  // there only the statistics compare, as in the next test.)
  while (computed.system().time < 6) {
    computed.step();
    rigid.step();
  }
  CHECK(rigid.wakes() > 1);  // woken in stages as the disturbance ran up the crystal
  const double dx = (computed.system().x - rigid.system().x).cwiseAbs().maxCoeff();
  const double dv = (computed.system().v - rigid.system().v).cwiseAbs().maxCoeff();
  INFO("max |dx| = " << dx << " d, max |dv| = " << dv << " u0, dormant " << rigid.dormant_count() << " of " << n);
  // Measured 2.9e-9 d and 7.8e-8 u0 (the 1e-8 u0 deviations left out, grown for a few time units).
  CHECK(dx < 3e-8);
  CHECK(dv < 1e-6);
}

TEST_CASE("over a whole impact the scattering is the same within statistical error", "[physics][dormant]") {
  const auto grains = jet(5, 30, 7);
  const auto wall = target(11);
  auto run = [&](double tol) {
    Simulation sim(params(tol, true), grains, wall, Zone{10.5, -5});
    std::vector<ScatterRecord> recs;
    while (sim.system().time < 70 && sim.in_flight() > 0) {
      sim.step();
      for (auto& r : sim.take_scattered()) recs.push_back(r);
    }
    return recs;
  };
  const auto a = scattering(run(0)), b = scattering(run(DemParams{}.wake_tol));
  const auto na = static_cast<double>(a.counts[0]), nb = static_cast<double>(b.counts[0]);
  INFO("psi0 computed " << a.psi0 << " +- " << a.psi0_sem_grains << " (" << na << " grains), dormant crystal "
                        << b.psi0 << " +- " << b.psi0_sem_grains << " (" << nb << ")");
  REQUIRE(na > 0.8 * static_cast<double>(grains.size()));
  CHECK(std::abs(a.psi0 - b.psi0) < 3 * std::hypot(a.psi0_sem_grains, b.psi0_sem_grains));
  CHECK(std::abs(a.psi_mean - b.psi_mean) < 3 * std::hypot(a.psi_mean_sem_grains, b.psi_mean_sem_grains));
  CHECK(std::abs(na - nb) < 0.03 * na);
}

TEST_CASE("grains that touch, feel gravity or move otherwise never sleep", "[physics][dormant]") {
  SECTION("a pair in contact moving together") {
    gj::ParticleSet g;
    g.resize(2);
    g.position.col(0) = Eigen::Vector3d(0, 0, 10);
    g.position.col(1) = Eigen::Vector3d(0, 0, 10.95);
    g.velocity.colwise() = Eigen::Vector3d(0, 0, -1);
    Simulation sim(params(1e-8, false), g, std::nullopt, Zone{});
    CHECK(sim.dormant_count() == 0);
  }
  SECTION("a jet under gravity") {
    DemParams p;
    p.mu = 0.2;
    p.gravity = Eigen::Vector3d(0, 0, -0.01);
    Simulation sim(p.resolve(false), jet(4, 10, 1), std::nullopt, Zone{});
    CHECK(sim.dormant_count() == 0);
  }
  SECTION("a jet whose grains do not share one velocity") {
    auto g = jet(4, 10, 1);
    g.velocity(0, 3) = 1e-3;
    Simulation sim(params(1e-8, false), g, std::nullopt, Zone{});
    CHECK_FALSE(sim.system().dormant[3]);  // awake, and it wakes the crystal within wake_margin of it
    CHECK(sim.dormant_count() > 0);
    CHECK(sim.dormant_count() < g.size() - 1);
  }
  SECTION("wake_tol = 0") {
    Simulation sim(params(0, false), jet(4, 10, 1), std::nullopt, Zone{});
    CHECK(sim.dormant_count() == 0);
  }
}

TEST_CASE("a wake undoes the overlap its woken grains had with the awake ones", "[physics][dormant]") {
  // The contact force between an awake grain and a dormant one is left out while the grain
  // sleeps; the woken and the dormant grains then move back along the jet, rigidly, until no
  // woken grain overlaps a particle awake before by more than wake_tol |u0| / sqrt(2 k_n / m)
  // (released, the pair would part at wake_tol |u0|; Simulation::wake). Checked against every
  // such pair, by brute force, before and after the move.
  const auto grains = jet(5, 30, 5);
  const auto wall = target(11);
  const Eigen::Vector3d upstream = -grains.velocity.col(0).normalized();
  for (const double tol : {1e-4, 1e-8}) {
    INFO("wake_tol " << tol);
    const auto p = params(tol, true);
    Simulation sim(p, grains, wall, Zone{10.5, -5});
    const double allowed = tol * grains.velocity.col(0).norm() / std::sqrt(2 * p.kn);
    const auto ng = grains.size();
    int checked = 0, moved = 0;
    double largest = 0, shifts = 0;
    while (sim.system().time < 30) {
      const std::vector<char> dormant_before = sim.system().dormant;
      const std::vector<char> active_before = sim.system().active;
      const auto wakes_before = sim.wakes();
      sim.step();
      if (sim.wakes() == wakes_before) continue;
      REQUIRE(sim.wakes() == wakes_before + 1);
      const auto& s = sim.system();
      const Eigen::Vector3d back = sim.last_wake_shift() * upstream;
      double before = 0, after = 0;
      for (Eigen::Index i = 0; i < ng; ++i) {
        if (!(dormant_before[i] && !s.dormant[i] && s.active[i])) continue;  // woken now
        for (Eigen::Index j = 0; j < s.size(); ++j) {
          const bool was_awake = j >= ng || (!dormant_before[j] && active_before[j] && s.active[j]);
          if (!was_awake) continue;
          const double r_before = (s.x.col(i) - back - s.x.col(j)).norm(), r_after = (s.x.col(i) - s.x.col(j)).norm();
          before = std::max(before, 1 - r_before);
          after = std::max(after, 1 - r_after);
        }
      }
      CHECK(sim.last_wake_overlap() == Approx(std::max(before, 0.0)).margin(1e-13));
      CHECK(after < std::max(allowed, before) + 1e-13);
      if (before > allowed) {
        CHECK(after == Approx(allowed).margin(1e-13));  // the least move that does it
        ++moved;
      } else {
        CHECK(sim.last_wake_shift() == 0);
      }
      CHECK(sim.last_wake_shift() <= 1.5 * std::max(before - allowed, 0.0) + 1e-13);  // (oblique contacts need more than the overlap)
      CHECK(sim.last_wake_shift() < p.skin / 4);  // the move was never cut short by its bound (Simulation::wake)
      largest = std::max(largest, sim.last_wake_overlap());
      shifts += sim.last_wake_shift();
      ++checked;
    }
    CHECK(checked > 1);
    if (tol == 1e-4) CHECK(moved > 0);
    CHECK(sim.max_wake_overlap() == largest);
    CHECK(sim.wake_shift() == shifts);
    INFO("largest overlap at a wake " << largest << " d over " << checked << " wakes, moved back " << shifts << " d");
    CHECK(largest < p.skin / 4);  // (the overlaps stay far below the skin; the shift's own bound is checked per wake)
  }
}
