// jetgen's lattice: geometry, counts, vacancies, determinism, cross-sections.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <vector>

#include "core/error.hpp"
#include "scene/jet.hpp"

using gj::scene::build_jet;
using gj::scene::JetSpec;

namespace {
constexpr double kPi = 3.14159265358979323846;

JetSpec circle(double d, double length, double fill, std::uint64_t seed = 3) {
  JetSpec s;
  s.diameter = d;
  s.length = length;
  s.fill = fill;
  s.seed = seed;
  return s;
}

// Smallest centre-centre distance, and the number of pairs at distance 1 (brute force).
std::pair<double, long> nearest(const Eigen::Matrix3Xd& x) {
  double best = 1e300;
  long at_d = 0;
  for (Eigen::Index i = 0; i < x.cols(); ++i)
    for (Eigen::Index j = i + 1; j < x.cols(); ++j) {
      const double r = (x.col(i) - x.col(j)).norm();
      best = std::min(best, r);
      if (std::abs(r - 1) < 1e-12) ++at_d;
    }
  return {best, at_d};
}
}  // namespace

TEST_CASE("full fcc jet: nearest-neighbour distance is exactly d and interior sites have 12", "[jetgen]") {
  const auto jet = build_jet(circle(6, 6, 1.0));
  const auto& x = jet.grains.position;
  const auto [dmin, pairs] = nearest(x);
  CHECK(dmin == Approx(1.0).epsilon(1e-12));
  // A grain well inside the crystal has exactly 12 neighbours at distance d.
  Eigen::Index centre = -1;
  double best = 1e9;
  const Eigen::Vector3d mid(0, 0, jet.params.real("z_lowest") + 3);
  for (Eigen::Index i = 0; i < x.cols(); ++i)
    if ((x.col(i) - mid).norm() < best) best = (x.col(i) - mid).norm(), centre = i;
  int nb = 0;
  for (Eigen::Index j = 0; j < x.cols(); ++j)
    if (j != centre && std::abs((x.col(j) - x.col(centre)).norm() - 1) < 1e-12) ++nb;
  CHECK(nb == 12);
  CHECK(pairs > 4 * x.cols());  // most grains have most of their 12 neighbours
}

TEST_CASE("jet with vacancies: no overlap, centres inside the cylinder, velocity (0,0,-u)", "[jetgen]") {
  auto spec = circle(10, 12, 0.6);
  spec.speed = 1.5;
  spec.gap = 2;
  const auto jet = build_jet(spec);
  const auto& x = jet.grains.position;
  CHECK(nearest(x).first >= 1 - 1e-12);
  for (Eigen::Index i = 0; i < x.cols(); ++i) {
    REQUIRE(x(0, i) * x(0, i) + x(1, i) * x(1, i) <= 25 * (1 + 1e-9));
    REQUIRE(x(2, i) >= 2.5 - 1e-12);  // lowest surface 2 d above z = 0
    REQUIRE(x(2, i) < 2.5 + 12);
    REQUIRE(jet.grains.velocity.col(i) == Eigen::Vector3d(0, 0, -1.5));
  }
  CHECK(!jet.grains.angular_velocity);  // a fresh jet has no spin state
}

TEST_CASE("site count matches the fcc density sqrt(2) A L and the vacancy count is exact", "[jetgen]") {
  for (double d : {4.5, 10.0, 20.0})
    for (double f : {0.3, 0.6, 0.9}) {
      const double length = 40;
      const auto jet = build_jet(circle(d, length, f, 7));
      const auto sites = jet.params.integer("sites");
      const auto n = jet.params.integer("count");
      const double expected = std::sqrt(2.0) * kPi * d * d / 4 * length;
      INFO("D = " << d << ", f = " << f << ", sites = " << sites << ", expected " << expected);
      // Lattice-point counting error of a disc: at most the sites in a boundary layer of width
      // a/2 (the in-plane spacing), i.e. a relative error below (pi D a/2) / (pi D^2 / 4) = 2a/D.
      CHECK(std::abs(sites / expected - 1) < 2 * std::sqrt(2.0) / d);
      CHECK(n == sites - std::llround((1 - f) * static_cast<double>(sites)));
      CHECK(jet.grains.size() == n);
      CHECK(jet.params.real("fill_realised") == Approx(f).margin(0.5 / static_cast<double>(sites)));
    }
}

TEST_CASE("the same seed gives the same grains, another seed other vacancies", "[jetgen]") {
  const auto a = build_jet(circle(8, 10, 0.7, 11));
  const auto b = build_jet(circle(8, 10, 0.7, 11));
  const auto c = build_jet(circle(8, 10, 0.7, 12));
  CHECK(a.grains.position == b.grains.position);
  REQUIRE(c.grains.size() == a.grains.size());
  CHECK(a.grains.position != c.grains.position);
}

TEST_CASE("elliptical jet: centres inside the ellipse, semi-axes and count from the area", "[jetgen]") {
  JetSpec s;
  s.area = 16;
  s.aspect = 2.5;
  s.length = 60;
  s.fill = 0.9;
  const auto jet = build_jet(s);
  const double a = std::sqrt(16 * 2.5 / kPi), b = std::sqrt(16 / (kPi * 2.5));
  CHECK(jet.params.real("semi_axis_x") == Approx(a));
  CHECK(jet.params.real("semi_axis_y") == Approx(b));
  CHECK(jet.params.real("eccentricity") == Approx((6.25 - 1) / (6.25 + 1)));
  const auto& x = jet.grains.position;
  double xmax = 0, ymax = 0;
  for (Eigen::Index i = 0; i < x.cols(); ++i) {
    REQUIRE(x(0, i) * x(0, i) / (a * a) + x(1, i) * x(1, i) / (b * b) <= 1 + 1e-9);
    xmax = std::max(xmax, std::abs(x(0, i)));
    ymax = std::max(ymax, std::abs(x(1, i)));
  }
  CHECK(xmax > 2 * ymax);  // really elongated along x
  const double expected = std::sqrt(2.0) * 16 * 60;
  CHECK(std::abs(jet.params.integer("sites") / expected - 1) < 0.15);
}

TEST_CASE("count mode gives exactly N grains at the requested fill", "[jetgen]") {
  for (std::int64_t want : {1, 17, 500, 2001}) {
    JetSpec s;
    s.diameter = 6;
    s.count = want;
    s.fill = 0.8;
    const auto jet = build_jet(s);
    CHECK(jet.grains.size() == want);
    CHECK(jet.params.real("fill_realised") == Approx(0.8).margin(1.5 / static_cast<double>(jet.params.integer("sites"))));
  }
}

TEST_CASE("bad jet specifications are refused", "[jetgen]") {
  using gj::InputError;
  using gj::UsageError;
  JetSpec none;
  none.length = 5;
  CHECK_THROWS_AS(build_jet(none), UsageError);
  auto both = circle(5, 5, 0.9);
  both.area = 3;
  CHECK_THROWS_AS(build_jet(both), UsageError);
  CHECK_THROWS_AS(build_jet(circle(5, 5, 1.5)), InputError);
  CHECK_THROWS_AS(build_jet(circle(5, 5, 0)), InputError);
  CHECK_THROWS_AS(build_jet(circle(5, 5, std::nan(""))), InputError);
  CHECK_THROWS_AS(build_jet(circle(-1, 5, 0.9)), InputError);
  CHECK_THROWS_AS(build_jet(circle(5, -5, 0.9)), InputError);
  auto fast = circle(5, 5, 0.9);
  fast.speed = std::numeric_limits<double>::infinity();
  CHECK_THROWS_AS(build_jet(fast), InputError);
}

TEST_CASE("a randomly oriented lattice stays fcc inside the cross-section, at the nominal density",
          "[jetgen]") {
  // An ellipse of 16 d^2 and aspect 2 (the v2 study's), 200 d long: the nominal fcc density gives
  // 16 * 200 * sqrt(2) = 4,525 sites; the aligned lattice, whose rows fit the ellipse, holds about
  // 16 % more. Turned and shifted at random, the count scatters about the nominal one.
  JetSpec s;
  s.area = 16;
  s.aspect = 2;
  s.length = 200;
  s.fill = 1.0;
  s.random_orientation = true;
  const double nominal = 16 * 200 * std::sqrt(2.0);
  const double a = std::sqrt(16 * 2 / kPi), b = std::sqrt(16 / (2 * kPi));
  double sum = 0, sum2 = 0;
  std::vector<double> angles;
  const int seeds = 24;
  for (int seed = 1; seed <= seeds; ++seed) {
    s.seed = static_cast<std::uint64_t>(seed);
    const auto jet = build_jet(s);
    const auto& x = jet.grains.position;
    for (Eigen::Index i = 0; i < x.cols(); ++i)
      REQUIRE(x(0, i) * x(0, i) / (a * a) + x(1, i) * x(1, i) / (b * b) <= 1 + 1e-9);
    if (seed <= 2) {  // the crystal is intact: nearest neighbours at exactly d, 12 of them inside
      const auto [dmin, pairs] = nearest(x.leftCols(1500));
      CHECK(dmin == Approx(1.0).epsilon(1e-9));
      CHECK(pairs > 2 * 1500);
    }
    angles.push_back(jet.params.real("lattice_angle"));
    const double n = static_cast<double>(x.cols());
    sum += n;
    sum2 += n * n;
  }
  const double mean = sum / seeds, sd = std::sqrt((sum2 - seeds * mean * mean) / (seeds - 1));
  CHECK(std::abs(mean - nominal) < 4 * sd / std::sqrt(double(seeds)));  // unbiased within 4 s.e.
  s.random_orientation = false;
  const auto aligned = static_cast<double>(build_jet(s).grains.position.cols());
  CHECK(aligned > 1.1 * nominal);          // the aligned lattice's excess ...
  CHECK(std::abs(mean - aligned) > 10 * sd / std::sqrt(double(seeds)));  // ... is gone
  s.random_orientation = true;
  std::sort(angles.begin(), angles.end());
  CHECK(std::adjacent_find(angles.begin(), angles.end()) == angles.end());  // a new angle per seed
  // The same seed gives the same jet; the vacancies' draws do not depend on the orientation.
  s.seed = 5;
  s.fill = 0.9;
  const auto one = build_jet(s), two = build_jet(s);
  CHECK(one.grains.position == two.grains.position);
  CHECK(one.params.integer("vacancies") == std::llround(0.1 * one.params.real("sites")));
}
