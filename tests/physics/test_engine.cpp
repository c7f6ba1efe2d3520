// The engine as a whole: neighbour search against brute force, grain-wall impacts, a jet on the
// target, thread-count determinism, and "only the effects a scene calls for".
#include <catch2/catch.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <set>
#include <stdexcept>
#include <utility>
#include <vector>

#ifdef _OPENMP
#include <omp.h>
#endif

#include "core/random.hpp"
#include "dem/neighbor.hpp"
#include "dem/simulation.hpp"
#include "scene/jet.hpp"
#include "scene/wall.hpp"

using namespace gj::dem;
using Eigen::Vector3d;

namespace {
// Two systems' contact state is the same: the same slots touch, and those slots hold the same
// springs and, with `records`, forces and torques (the others hold nothing meaningful, System;
// nor does the padding of a slot's record; nor the forces of a system without pair records).
bool same_contact_state(const System& a, const System& b, bool records = true) {
  if (a.touching != b.touching || a.history.size() != b.history.size()) return false;
  const std::size_t stride = a.history.size() / std::max<std::size_t>(a.touching.size(), 1);
  const std::size_t h = stride == static_cast<std::size_t>(history_stride(3)) ? 3 : stride;
  for (std::size_t k = 0; k < a.touching.size(); ++k) {
    if (!a.touching[k]) continue;
    const auto c = static_cast<Eigen::Index>(k);
    if (records && a.pair_force.col(c).head<3>() != b.pair_force.col(c).head<3>()) return false;
    if (records && a.has_spin && a.pair_torque.col(c).head<3>() != b.pair_torque.col(c).head<3>()) return false;
    for (std::size_t m = 0; m < h; ++m)
      if (a.history[k * stride + m] != b.history[k * stride + m]) return false;
  }
  return true;
}
constexpr double kPi = 3.14159265358979323846;

DemParams::Resolved params(double mu, bool wall = true) {
  DemParams p;
  p.mu = mu;
  return p.resolve(wall);
}

// A small jet (D 5 d, L 12 d) and a 9 d target: an impact with contacts within a few thousand steps.
struct SmallScene {
  gj::ParticleSet grains;
  gj::Wall wall;
};
SmallScene small_scene(std::uint64_t seed) {
  gj::scene::JetSpec js;
  js.diameter = 5;
  js.length = 12;
  js.seed = seed;
  gj::scene::WallSpec ws;
  ws.diameter = 9;
  return {gj::scene::build_jet(js).grains, gj::scene::build_wall(ws)};
}
}  // namespace

TEST_CASE("cell list and brute force give identical pair lists, also on cell faces", "[physics][neighbor]") {
  gj::Rng rng(42);
  for (int trial = 0; trial < 8; ++trial) {
    const Eigen::Index ng = 400, nw = 60, n = ng + nw;
    Eigen::Matrix3Xd x(3, n);
    const double cutoff = 1.2;
    // The last two trials crowd every particle into a few cells (hundreds of candidates each).
    const double side = trial < 6 ? 8 : 2.5;
    for (Eigen::Index i = 0; i < n; ++i)
      for (int c = 0; c < 3; ++c) {
        double v = side * rng.uniform();
        // Half the trials put particles exactly on cell faces (multiples of the cell size).
        if (trial % 2 == 1) v = cutoff * std::floor(v / cutoff * 2) / 2;
        x(c, i) = v;
      }
    std::vector<char> active(n, 1);
    for (Eigen::Index i = 0; i < ng; i += 7) active[i] = 0;  // some grains have scattered
    const auto a = build_cell_list(x, active, ng, cutoff);
    const auto b = build_brute_force(x, active, ng, cutoff);
    CHECK(a.start == b.start);
    CHECK(a.partner == b.partner);
    CHECK(a.rstart == b.rstart);
    CHECK(a.rslot == b.rslot);
    REQUIRE(a.size() > 100);
    for (std::size_t k = 0; k < a.size(); ++k) REQUIRE(a.partner[k] < n);
  }
}

TEST_CASE("the wall reaches System as built, each particle's links indexed once in link order", "[physics][wall]") {
  gj::scene::WallSpec ws;
  ws.diameter = 7;
  ws.jitter = 0.1;
  const gj::Wall wall = gj::scene::build_wall(ws);
  gj::ParticleSet g;
  g.resize(1);
  g.position.col(0) = Vector3d(0, 0, 5);
  const Simulation sim(params(0.2), g, wall, Zone{});
  const WallTopology& w = sim.system().wall;
  CHECK(w.anchor == wall.anchor);
  CHECK(w.links == wall.links);
  CHECK(w.rest == wall.rest);
  CHECK(sim.system().x.rightCols(wall.size()) == wall.anchor);
  // Each link k once at each end: (k, +1) in its first particle's range, (k, -1) in its second's,
  // each range ascending in k.
  REQUIRE(w.lstart.size() == static_cast<std::size_t>(wall.size()) + 1);
  REQUIRE(w.lentries.size() == 2 * wall.links.size());
  std::vector<int> seen(wall.links.size(), 0);
  for (Eigen::Index q = 0; q < wall.size(); ++q)
    for (std::int32_t e = w.lstart[q]; e < w.lstart[q + 1]; ++e) {
      const auto [k, sign] = w.lentries[e];
      CHECK(wall.links[k][sign > 0 ? 0 : 1] == q);
      if (e > w.lstart[q]) CHECK(w.lentries[e - 1].first < k);
      seen[k] += sign > 0 ? 1 : 2;
    }
  CHECK(std::all_of(seen.begin(), seen.end(), [](int v) { return v == 3; }));
  const Simulation bare(params(0.2, false), g, std::nullopt, Zone{});
  CHECK(bare.system().wall.lstart == std::vector<std::int32_t>{0});
  CHECK(bare.system().wall.lentries.empty());
}

TEST_CASE("grain-wall oblique impacts from 0 to 89 degrees never gain kinetic energy", "[physics][wall][energy]") {
  gj::scene::WallSpec ws;
  ws.diameter = 9;
  const auto wall = gj::scene::build_wall(ws);
  for (double mu : {0.0, 0.2, 1.0})
    for (int deg = 0; deg < 90; deg += 4) {
      const double th = deg * kPi / 180;
      gj::ParticleSet g;
      g.resize(1);
      // Aimed at the wall particle at the centre, arriving at angle th from the normal.
      const Vector3d v(std::sin(th), 0, -std::cos(th));
      g.position.col(0) = Vector3d(0, 0, -0.5) + Vector3d(0, 0, 1.0 + 1e-6) - 0.01 * v / v.norm();
      g.position.col(0) -= 0.05 * v;
      g.velocity.col(0) = v;
      Simulation sim(params(mu), g, wall, Zone{});
      const double before = sim.grain_kinetic_energy();
      for (int k = 0; k < 1500; ++k) sim.step();
      INFO("mu = " << mu << ", angle " << deg << " deg");
      CHECK(sim.grain_kinetic_energy() <= before * (1 + 1e-12));
    }
}

namespace {
// One jet (D 5 d, L 30 d, f = 0.9, mu = 0.2) on an 11 d target, run to t = 60: what the
// physics and the bookkeeping of each run must satisfy, whatever the chaos of the flow.
struct JetRun {
  Eigen::Index n = 0, scattered = 0, in_flight = 0;
  bool once_each = false, states_match = false;
  double closest_wall = 1e9;  // least grain-wall centre distance over the target, rim excluded
  double lowest = 1e9;        // least grain centre height there
  double displaced = 0;       // the wall's largest distance from its anchors at the end
  bool wall_without_spin = false;  // the wall's spins all zero at the end (the contact law relies on it)
};
JetRun jet_on_target(std::uint64_t seed) {
  gj::scene::JetSpec js;
  js.diameter = 5;
  js.length = 30;
  js.fill = 0.9;
  js.seed = seed;
  const auto jet = gj::scene::build_jet(js);
  gj::scene::WallSpec ws;
  ws.diameter = 11;
  const auto wall = gj::scene::build_wall(ws);
  const double r_tar = 5.5;
  Simulation sim(params(0.2), jet.grains, wall, Zone{r_tar + 5, -5});
  JetRun out;
  out.n = jet.grains.size();
  const Eigen::Index n = out.n;
  std::set<std::int64_t> ids;
  std::int64_t records = 0;
  while (sim.system().time < 60 && sim.in_flight() > 0) {
    sim.step();
    for (const auto& r : sim.take_scattered()) {
      ids.insert(r.id);
      ++records;
    }
    const auto& s = sim.system();
    if (s.step % 20 == 0)
      for (Eigen::Index i = 0; i < n; ++i)
        if (s.active[i] && s.x.col(i).head<2>().norm() < r_tar - 1) {
          out.lowest = std::min(out.lowest, s.x(2, i));
          for (Eigen::Index q = n; q < s.size(); ++q) out.closest_wall = std::min(out.closest_wall, (s.x.col(i) - s.x.col(q)).norm());
        }
  }
  const auto& s = sim.system();
  out.scattered = static_cast<Eigen::Index>(ids.size());
  out.in_flight = sim.in_flight();
  out.once_each = records == static_cast<std::int64_t>(ids.size());
  out.states_match = true;
  for (Eigen::Index i = 0; i < n; ++i) out.states_match = out.states_match && s.state[i] == (ids.count(i) ? 1 : 0);
  out.displaced = (s.x.rightCols(s.n_wall) - s.wall.anchor).colwise().norm().maxCoeff();
  out.wall_without_spin = s.has_spin && (s.w.rightCols(s.n_wall).array() == 0).all();
  return out;
}
}  // namespace

TEST_CASE("a jet on the target: nothing passes through, every grain counted once, wall back at its anchors",
          "[physics][jet]") {
  // The largest overlap of one grain arriving at u0 on a wall particle (reduced mass m/2, no
  // dashpot): u0 sqrt(m_eff / k_n) = 0.032 d; the crystal behind it pushes a little further.
  const double delta_impact = std::sqrt(0.5 / 498.0);
  std::vector<double> fraction;
  for (const std::uint64_t seed : {5, 6, 7, 8, 9, 10}) {
    const auto r = jet_on_target(seed);
    INFO("seed " << seed << ": " << r.scattered << " of " << r.n << " scattered, closest grain-wall distance "
                 << r.closest_wall << ", lowest centre " << r.lowest << ", wall displaced " << r.displaced);
    REQUIRE(r.n > 500);
    CHECK(r.once_each);  // scattered once each
    CHECK(r.scattered + r.in_flight == r.n);
    CHECK(r.states_match);
    // Nothing sinks into the target: over it, no grain comes closer to a wall particle than
    // d - 1.2 delta_impact (measured: 0.9673 d on every seed, an overlap of 1.03 delta_impact,
    // set by the jet's first layer arriving on the target). The wall itself
    // sags on its soft tethers (k_p = 10, against k_n = 498), so the grains' centres go down with
    // it, to 0.08 d measured: still above the target's surface.
    CHECK(r.closest_wall > 1 - 1.2 * delta_impact);
    CHECK(r.lowest > 0.0);
    // Ring-down: with the grains gone or at rest, the tethers bring the wall back to its anchors
    // (measured: 8e-5 to 3.3e-3 d).
    CHECK(r.displaced < 0.02);
    CHECK(r.wall_without_spin);
    fraction.push_back(static_cast<double>(r.scattered) / static_cast<double>(r.n));
  }
  double mean = 0, var = 0;
  for (double f : fraction) mean += f / fraction.size();
  for (double f : fraction) var += (f - mean) * (f - mean) / (fraction.size() - 1);
  const double se = std::sqrt(var / fraction.size());
  // Most of the jet has left by t = 60, however the flow's chaos falls: the scattered fraction
  // varies from seed to seed (measured 0.802 to 0.809, mean 0.806, s.e. 0.001 over six seeds),
  // so the test bounds the mean, 4 s.e. below it, not one run's count.
  INFO("scattered fractions: mean " << mean << ", s.e. " << se << " over " << fraction.size() << " seeds");
  CHECK(mean - 4 * se > 0.78);
  CHECK(se < 0.01);
}

TEST_CASE("the pair pass gives each grain the law summed over its contacts, found by brute force", "[physics][pairs]") {
  // A dense random cloud: 800 grains in a box at volume fraction ~0.55, placed at random (overlaps
  // up to ~d), with random velocities and spins: ~1,500 contacts. The forces the engine
  // computes when the simulation starts (springs all zero) against the contact law applied to
  // every pair i < j closer than d, summed directly: the pass must find exactly these contacts
  // (it tests the distances of many slots at once, in lanes of four) on one thread and on two.
  const int n = 800;
  const double side = std::cbrt(n * (kPi / 6) / 0.55);
  gj::Rng rng(17);
  gj::ParticleSet grains;
  grains.resize(n);
  grains.angular_velocity = Eigen::Matrix3Xd(3, n);
  for (int i = 0; i < n; ++i)
    for (int c = 0; c < 3; ++c) {
      grains.position(c, i) = side * rng.uniform();
      grains.velocity(c, i) = 2 * rng.uniform() - 1;
      (*grains.angular_velocity)(c, i) = 2 * rng.uniform() - 1;
    }
  const auto p = params(0.3, false);
  // docs/MODEL.md's law for a new contact (zero spring), written here rather than taken from
  // dem/kernels.hpp: F_n = k_n delta - eta_n g.n; the spring takes g_t dt in the step, so
  // F~_t = -(k_t dt + eta_t) g_t, capped at mu max(F_n, 0); torque on i and j -(d/2) n x F_t.
  REQUIRE(p.kn == 498.0);
  REQUIRE(p.kt == Approx(0.2 * 498.0).epsilon(1e-15));
  REQUIRE(p.eta_t == Approx(0.5 * p.eta_n).epsilon(1e-15));
  auto law = [&](const Vector3d& r_ij, const Vector3d& g, const Vector3d& w_sum, Vector3d& force, Vector3d& torque) {
    const double r = r_ij.norm();
    const Vector3d u = r_ij / r;
    const double f_n = p.kn * (1.0 - r) - p.eta_n * g.dot(u);
    const Vector3d g_t = g - g.dot(u) * u - 0.5 * w_sum.cross(u);
    Vector3d f_t = -(p.kt * p.dt + p.eta_t) * g_t;
    const double cap = p.mu * std::max(f_n, 0.0);
    if (f_t.norm() > cap) f_t *= cap / f_t.norm();
    force = f_n * u + f_t;
    torque = -0.5 * u.cross(f_t);
  };
  Eigen::Matrix3Xd f = Eigen::Matrix3Xd::Zero(3, n), t = Eigen::Matrix3Xd::Zero(3, n);
  std::int64_t contacts = 0, pulling = 0;
  for (int i = 0; i < n; ++i)
    for (int j = i + 1; j < n; ++j) {
      const Vector3d r_ij = grains.position.col(i) - grains.position.col(j);
      const double r2 = r_ij.squaredNorm();
      if (!(r2 < 1.0 - 2e-12)) continue;
      const Vector3d w_sum = grains.angular_velocity->col(i) + grains.angular_velocity->col(j);
      Vector3d fc, tc;
      law(r_ij, Vector3d(grains.velocity.col(i) - grains.velocity.col(j)), w_sum, fc, tc);
      f.col(i) += fc;
      f.col(j) -= fc;
      t.col(i) += tc;
      t.col(j) += tc;
      ++contacts;
      if (p.kn * (1.0 - std::sqrt(r2)) < p.eta_n * r_ij.dot(grains.velocity.col(i) - grains.velocity.col(j)) / std::sqrt(r2))
        ++pulling;
    }
  // Contacts with F_n < 0 are among them (the cap is then zero: mu max(F_n, 0)).
  REQUIRE(pulling > 10);
  REQUIRE(contacts > n);
  const double scale = f.colwise().norm().maxCoeff();
#ifdef _OPENMP
  const std::vector<int> team = {1, 2};
#else
  const std::vector<int> team = {1};
#endif
  for (const int threads : team) {
#ifdef _OPENMP
    omp_set_num_threads(threads);
#endif
    Simulation sim(p, grains, std::nullopt, Zone{}, 10.0);
    const System& s = sim.system();
#ifdef _OPENMP
    omp_set_num_threads(1);
#endif
    INFO(threads << " thread(s): " << s.list.size() << " listed slots, " << contacts << " contacts");
    // (one thread: the one-pass loop; two: the pass per range, then the gather across them)
    if (threads == 1)
      CHECK(s.gathered == 0);
    else
      CHECK(s.gathered > 0);
    CHECK(s.contacts == contacts);
    CHECK(static_cast<std::int64_t>(std::count(s.touching.begin(), s.touching.end(), 1)) == contacts);
    // (the sums are added in another order and the law written another way here: round-off
    // only; a missed or extra contact also changes the counts above). m = 1 and
    // I = (2/5) m (d/2)^2 = 0.1 of a solid sphere, written here rather than taken from the code.
    const double mass = 1.0, inertia = 0.4 * 0.25;
    INFO("largest differences " << (s.a.leftCols(n) * mass - f).cwiseAbs().maxCoeff() / scale << " (force), "
                                << (s.alpha.leftCols(n) * inertia - t).cwiseAbs().maxCoeff() / scale << " (torque) of the largest force");
    CHECK((s.a.leftCols(n) * mass - f).cwiseAbs().maxCoeff() < 1e-14 * scale);
    CHECK((s.alpha.leftCols(n) * inertia - t).cwiseAbs().maxCoeff() < 1e-14 * scale);
  }
}

TEST_CASE("the same run gives bitwise the same state on 1 and 2 threads", "[physics][determinism]") {
#ifdef _OPENMP
  // One thread takes the single-pass force loop, two and three the pair pass (partners summed at
  // once where one thread owns all their pairs) and the gather for the others, with AB2 mostly
  // with each thread's integration inside it, and ranges cut by measured times (range_split.hpp),
  // so the cuts differ from run to run.
  const auto scene = small_scene(2);
  for (const double mu : {0.3, 0.0})
    for (const auto integ : {Integrator::ab2, Integrator::vv}) {
      DemParams p;
      p.mu = mu;
      p.integrator = integ;
      const auto resolved = p.resolve(true);
      auto run = [&](int threads) {
        omp_set_num_threads(threads);
        Simulation sim(resolved, scene.grains, scene.wall, Zone{9.5, -5});
        sim.set_min_pairs_per_thread(0);  // (the scene is small: share its steps all the same)
        for (int k = 0; k < 4000; ++k) sim.step();
        omp_set_num_threads(1);
        return std::make_pair(sim.system(), sim.fused_steps());
      };
      const auto [a, fused_a] = run(1);
      CHECK(fused_a == 0);
      for (const int threads : {2, 3}) {
        const auto [b, fused_b] = run(threads);
        INFO("mu = " << mu << (integ == Integrator::ab2 ? ", ab2" : ", vv") << ", " << threads << " threads");
        REQUIRE(a.contacts > 0);
        // both paths were taken: grains gathered from their slots, and grains summed at once
        CHECK(b.gathered > b.n_wall);
        CHECK(b.gathered < static_cast<std::int64_t>(b.awake.size()));
        // AB2 integrates inside the force pass in every step but the first and those with a
        // pair-list build (and the step after a wake); velocity Verlet never does
        if (integ == Integrator::ab2)
          CHECK(fused_b > 3000);
        else
          CHECK(fused_b == 0);
        CHECK(a.x == b.x);
        CHECK(a.v == b.v);
        CHECK(a.a == b.a);
        CHECK(a.w == b.w);
        CHECK(same_contact_state(a, b));
      }
    }
#else
  SUCCEED("built without OpenMP: one thread only");
#endif
}

TEST_CASE("steps with a short pair list run on one thread and the rest on all: bitwise the same", "[physics][determinism]") {
#ifdef _OPENMP
  // Below min_pairs_per_thread pairs per thread a step takes the one-thread path (never fused);
  // a run that crosses the bound switches between the paths and still gives the one-thread
  // run's state bit for bit.
  const auto scene = small_scene(2);
  DemParams p;
  p.mu = 0.3;
  const auto resolved = p.resolve(true);
  auto run = [&](int threads, std::size_t min_pairs) {
    omp_set_num_threads(threads);
    Simulation sim(resolved, scene.grains, scene.wall, Zone{9.5, -5});
    sim.set_min_pairs_per_thread(min_pairs);
    std::size_t fewest = SIZE_MAX, most = 0;
    for (int k = 0; k < 4000; ++k) {
      sim.step();
      // (read-only access: the writable system() would make the next step remake its runs)
      const std::size_t pairs = std::as_const(sim).system().list.size();
      fewest = std::min(fewest, pairs);
      most = std::max(most, pairs);
    }
    omp_set_num_threads(1);
    return std::make_tuple(sim.system(), sim.fused_steps(), sim.unshared_steps(), fewest, most);
  };
  const auto [a, fused_a, unshared_a, fewest, most] = run(1, Simulation::kMinPairsPerThread);
  CHECK(unshared_a == 0);  // (one thread: nothing to share)
  REQUIRE(most > fewest + 10);
  // never shared: the default bound is far above this scene's list
  REQUIRE(most < 2 * Simulation::kMinPairsPerThread);
  const auto [b, fused_b, unshared_b, fewest_b, most_b] = run(2, Simulation::kMinPairsPerThread);
  CHECK(unshared_b == 4000);
  CHECK(fused_b == 0);
  // shared only while the list is long: a bound between its shortest and longest
  const std::size_t bound = (fewest + most) / 4;  // per thread, two threads
  const auto [c, fused_c, unshared_c, fewest_c, most_c] = run(2, bound);
  INFO("pairs " << fewest << " ... " << most << ", shared from " << 2 * bound << ", fused steps " << fused_c
                << ", unshared " << unshared_c);
  CHECK(unshared_c > 0);
  CHECK(unshared_c < 4000);
  CHECK(fused_c > 0);
  for (const auto* s : {&b, &c}) {
    CHECK(a.x == s->x);
    CHECK(a.v == s->v);
    CHECK(a.w == s->w);
    CHECK(same_contact_state(a, *s));
  }
#else
  SUCCEED("built without OpenMP: one thread only");
#endif
}

TEST_CASE("steps moved between the team and one thread by the team choice: bitwise the same", "[physics][determinism]") {
#ifdef _OPENMP
  // --thread-policy adaptive (dem/team_choice.hpp) moves the steps between the team and one
  // thread as the times it measures say. Here every trial "wins" (a margin below -1: the other
  // choice is taken however slow), so the run changes between the two every few steps, in the
  // middle of AB2's fused steps too, and must still give the one-thread run's state bit for bit.
  const auto scene = small_scene(2);
  for (const auto integ : {Integrator::ab2, Integrator::vv}) {
    DemParams p;
    p.mu = 0.3;
    p.integrator = integ;
    const auto resolved = p.resolve(true);
    auto run = [&](int threads, bool adaptive) {
      omp_set_num_threads(threads);
      Simulation sim(resolved, scene.grains, scene.wall, Zone{9.5, -5});
      sim.set_min_pairs_per_thread(0);
      TeamChoice::Settings flip;
      flip.block = 7;
      flip.first_stretch = flip.after_change = flip.longest = 3;
      flip.margin = -1e9;
      sim.set_team_choice(TeamChoice(adaptive, flip));
      for (int k = 0; k < 3000; ++k) sim.step();
      omp_set_num_threads(1);
      return std::make_tuple(sim.system(), sim.team_choice().steps_alone(), sim.team_choice().changes(),
                             sim.fused_steps());
    };
    const auto [a, alone_a, changes_a, fused_a] = run(1, false);
    const auto [b, alone_b, changes_b, fused_b] = run(2, true);
    INFO((integ == Integrator::ab2 ? "ab2" : "vv") << ": " << alone_b << " steps alone, " << changes_b
                                                   << " changes, " << fused_b << " fused");
    CHECK(alone_a == 0);
    CHECK(changes_b > 50);
    CHECK(alone_b > 500);
    CHECK(alone_b < 2500);
    if (integ == Integrator::ab2) CHECK(fused_b > 300);
    CHECK(a.x == b.x);
    CHECK(a.v == b.v);
    CHECK(a.a == b.a);
    CHECK(a.w == b.w);
    CHECK(same_contact_state(a, b));
  }
#else
  SUCCEED("built without OpenMP: one thread only");
#endif
}

TEST_CASE("work between steps runs on the threads the team choice has chosen", "[physics][threads]") {
#ifdef _OPENMP
  // Bringing the dormant grains up to date and copying a frame run between steps: on the team
  // while the steps run on it, on one thread while the team choice has found one faster (with a
  // core busy elsewhere, a region on the team would wait for that core's turn).
  const auto scene = small_scene(2);
  const auto resolved = DemParams{}.resolve(true);
  omp_set_num_threads(2);
  {
    Simulation sim(resolved, scene.grains, scene.wall, Zone{9.5, -5});
    sim.set_team_choice(TeamChoice(false));
    CHECK(sim.threads_between_steps() == 2);  // fixed: always the team
  }
  Simulation sim(resolved, scene.grains, scene.wall, Zone{9.5, -5});
  sim.set_min_pairs_per_thread(0);
  TeamChoice::Settings flip;  // every trial wins: the choice changes every few blocks
  flip.block = 7;
  flip.first_stretch = flip.after_change = flip.longest = 3;
  flip.margin = -1e9;
  sim.set_team_choice(TeamChoice(true, flip));
  CHECK(sim.threads_between_steps() == 1);  // an adaptive run starts on one thread
  int on_team = 0, alone = 0;
  for (int k = 0; k < 300; ++k) {
    sim.step();
    const int expected = sim.team_choice().team() ? 2 : 1;
    CHECK(sim.threads_between_steps() == expected);
    (expected == 2 ? on_team : alone) += 1;
    (void)sim.system();  // (the dormant grains brought up to date under that limit)
    CHECK(gj::max_threads() == 2);  // and the setting restored after it
  }
  CHECK(on_team > 50);
  CHECK(alone > 50);
  omp_set_num_threads(1);
#else
  SUCCEED("built without OpenMP: one thread only");
#endif
}

TEST_CASE("AB2's runs split in place as grains scatter: the run of runs remade at every step", "[physics][determinism]") {
  // A scattering splits the runs of consecutive active particles in place (Runs::leave,
  // dem/integrate.cpp); a caller taking the writable system() makes the next step remake them
  // from the flags (Runs::update). Taking it before every step must change nothing, bit for bit, in a run
  // where many grains scatter.
  const auto scene = small_scene(3);
  auto run = [&](bool remake) {
    Simulation sim(params(0.3), scene.grains, scene.wall, Zone{6, -2});
    for (int k = 0; k < 6000; ++k) {
      if (remake) (void)sim.system();
      sim.step();
    }
    return std::make_pair(sim.system(), sim.in_flight());
  };
  const auto [a, left_a] = run(false);
  const auto [b, left_b] = run(true);
  INFO(left_a << " of " << scene.grains.size() << " grains still in flight");
  REQUIRE(left_a < scene.grains.size() - 50);  // many scattered
  CHECK(left_a == left_b);
  CHECK(a.x == b.x);
  CHECK(a.v == b.v);
  CHECK(a.w == b.w);
  CHECK(same_contact_state(a, b));
}

TEST_CASE("grains renumbered to keep those in flight together: the run bitwise the same", "[physics][determinism]") {
  // Simulation::set_renumbering moves the scattered grains before the others at builds, each group
  // in its order (System::input_index): every sum and every pair's order of additions stay as
  // they were, so the state read back in the input's order, the scattering records and the
  // springs a checkpoint would store must be bitwise those of the run that never renumbers, on
  // one thread and on two (the pair pass and its gather), with the dormant crystal on. A short
  // skin makes builds frequent, so that grains also leave in steps that renumber; the jet is
  // long enough for its crystal to be still dormant while the first grains scatter. The jet in
  // jetgen's order (planes up the jet: its dormant grains lie after the stretch a renumbering
  // moves) and reversed (they lie in it, so their crystal's list must follow).
  gj::scene::JetSpec js;
  js.diameter = 5;
  js.length = 40;
  js.seed = 3;
  gj::scene::WallSpec ws;
  ws.diameter = 9;
  const gj::ParticleSet built = gj::scene::build_jet(js).grains;
  const bool reversed = GENERATE(false, true);
  INFO((reversed ? "the jet's grains in reverse order" : "the jet's grains in jetgen's order"));
  gj::ParticleSet grains = built;
  if (reversed) {
    grains.position = built.position.rowwise().reverse();
    grains.velocity = built.velocity.rowwise().reverse();
    if (built.angular_velocity) grains.angular_velocity = built.angular_velocity->rowwise().reverse().eval();
  }
  const SmallScene scene{grains, gj::scene::build_wall(ws)};
  DemParams dp;
  dp.mu = 0.3;
  dp.skin = 0.02;
  const auto resolved = dp.resolve(true);
  const Eigen::Index ng = scene.grains.size();
  struct Seen {
    Eigen::Matrix3Xd x, v, w, a;
    std::vector<char> active;
    std::vector<std::int8_t> state;
    std::vector<std::array<std::int32_t, 2>> pairs;
    std::vector<double> springs;
    std::vector<ScatterRecord> scattered;
    bool renumbered = false;
  };
  bool dormant_while_scattered = false;
  auto run = [&](std::int64_t every, int threads) {
#ifdef _OPENMP
    omp_set_num_threads(threads);
#endif
    Simulation sim(resolved, scene.grains, scene.wall, Zone{6, -2});
    sim.set_min_pairs_per_thread(0);
    sim.set_renumbering(every);
    std::vector<Seen> seen;
    for (int block = 0; block < 6; ++block) {
      for (int k = 0; k < 1000; ++k) sim.step();
      const System& s = sim.system();
      Seen o{s.x, s.v, s.w, s.a, s.active, s.state, {}, {}, sim.take_scattered(), false};
      dormant_while_scattered = dormant_while_scattered || (sim.dormant_count() > 0 && sim.in_flight() < ng);
      for (Eigen::Index k = 0; k < ng; ++k) {  // (the grains in the input's order)
        const Eigen::Index i = s.input_index[static_cast<std::size_t>(k)];
        o.renumbered = o.renumbered || i != k;
        o.x.col(i) = s.x.col(k), o.v.col(i) = s.v.col(k), o.w.col(i) = s.w.col(k), o.a.col(i) = s.a.col(k);
        o.active[static_cast<std::size_t>(i)] = s.active[static_cast<std::size_t>(k)];
        o.state[static_cast<std::size_t>(i)] = s.state[static_cast<std::size_t>(k)];
      }
      sim.contact_history(o.pairs, o.springs);
      for (auto& [i, j] : o.pairs) {
        i = s.input_index[static_cast<std::size_t>(i)];
        if (j < ng) j = s.input_index[static_cast<std::size_t>(j)];
      }
      seen.push_back(std::move(o));
    }
#ifdef _OPENMP
    omp_set_num_threads(1);
#endif
    return std::make_pair(seen, sim.in_flight());
  };
  const auto [plain, left] = run(0, 1);
  INFO(left << " of " << ng << " grains still in flight");
  REQUIRE(left < ng - 50);  // many scattered
  REQUIRE(dormant_while_scattered);
  for (const std::int64_t every : {1, 3})
    for (const int threads : {1, 2}) {
      const auto [b, left_b] = run(every, threads);
      INFO("renumbered every " << every << " builds, " << threads << " threads");
      CHECK(left_b == left);
      CHECK(b.back().renumbered);
      for (std::size_t m = 0; m < plain.size(); ++m) {
        INFO("after " << 1000 * (m + 1) << " steps");
        const Seen &p = plain[m], &q = b[m];
        CHECK(p.x == q.x);
        CHECK(p.v == q.v);
        CHECK(p.w == q.w);
        CHECK(p.a == q.a);
        CHECK(p.active == q.active);
        CHECK(p.state == q.state);
        CHECK(p.pairs == q.pairs);  // (in the same order: the renumbering keeps it)
        CHECK(p.springs == q.springs);
        REQUIRE(p.scattered.size() == q.scattered.size());
        for (std::size_t r = 0; r < p.scattered.size(); ++r) {
          CHECK(p.scattered[r].id == q.scattered[r].id);
          CHECK(p.scattered[r].position == q.scattered[r].position);
          CHECK(p.scattered[r].velocity == q.scattered[r].velocity);
        }
      }
    }
}

TEST_CASE("the pair list's skin changes when lists are built, not the trajectory", "[physics][determinism]") {
  // Only pairs in contact carry a force, every pair closer than d is listed whatever the skin,
  // and each particle sums its forces in a fixed order: so the skin (how often the list is
  // rebuilt, how many pairs it holds) cannot change a single bit.
  const auto scene = small_scene(4);
  auto run = [&](double skin) {
    DemParams p;
    p.mu = 0.3;
    p.skin = skin;
    Simulation sim(p.resolve(true), scene.grains, scene.wall, Zone{9.5, -5});
    for (int k = 0; k < 4000; ++k) sim.step();
    return std::make_pair(sim.system(), sim.list_builds());
  };
  const auto [a, builds_a] = run(0.2);
  const auto [b, builds_b] = run(0.5);
  REQUIRE(a.contacts > 0);
  CHECK(builds_a > builds_b);
  CHECK(a.x == b.x);
  CHECK(a.v == b.v);
  CHECK(a.w == b.w);
}

TEST_CASE("a frictionless scene has no springs and no spin state, a frictional one has both", "[physics][effects]") {
  gj::ParticleSet g;
  g.resize(2);
  g.position.col(1) = Vector3d(0.99, 0, 0);
  Simulation smooth(params(0.0, false), g, std::nullopt, Zone{});
  CHECK(!smooth.system().has_spin);
  CHECK(smooth.system().w.size() == 0);
  CHECK(smooth.system().history.empty());
  CHECK(smooth.system().pair_torque.size() == 0);
  Simulation rough(params(0.2, false), g, std::nullopt, Zone{});
  CHECK(rough.system().has_spin);
  CHECK(rough.system().w.cols() == 2);
  CHECK(rough.system().history.size() == static_cast<std::size_t>(history_stride(3)) * rough.system().list.size());
}

TEST_CASE("a run that keeps no pair forces steps bitwise the same, and its virial is refused",
          "[physics][effects][determinism]") {
  // Without pair records the one-thread pass skips each contact's force and torque in its slot
  // (System::pair_records): nothing but the contact virial reads them there.
  const auto scene = small_scene(4);
  for (const double mu : {0.3, 0.0}) {
    INFO("mu = " << mu);
    auto run = [&](bool records) {
      Simulation sim(params(mu), scene.grains, scene.wall, Zone{9.5, -5});
      sim.set_pair_records(records);
      for (int k = 0; k < 3000; ++k) sim.step();
      return sim.system();
    };
    const System kept = run(true), bare = run(false);
    REQUIRE(kept.contacts > 0);
    CHECK(kept.contacts == bare.contacts);
    CHECK(kept.x == bare.x);
    CHECK(kept.v == bare.v);
    CHECK(kept.a == bare.a);
    CHECK(kept.w == bare.w);
    CHECK(kept.alpha == bare.alpha);
    CHECK(same_contact_state(kept, bare, false));  // the same slots touch, with the same springs
    // the records were kept where asked: some touching slot holds a force
    bool any_force = false;
    for (std::size_t k = 0; k < kept.touching.size(); ++k)
      if (kept.touching[k] && !kept.pair_force.col(static_cast<Eigen::Index>(k)).head<3>().isZero()) any_force = true;
    CHECK(any_force);
    CHECK_NOTHROW(grain_virial(kept));
    CHECK_THROWS_AS(grain_virial(bare), std::logic_error);
  }
}
