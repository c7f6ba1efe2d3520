// wallgen's target: triangular lattice, disc, links and rest lengths.
#include <catch2/catch.hpp>

#include <cmath>
#include <set>

#include "core/error.hpp"
#include "scene/wall.hpp"

using gj::scene::build_wall;
using gj::scene::WallSpec;

TEST_CASE("wall: triangular lattice of spacing d inside the disc at z = -d/2", "[wallgen]") {
  for (double d : {5.0, 10.0, 22.0}) {
    WallSpec s;
    s.diameter = d;
    const auto w = build_wall(s);
    const auto& x = w.anchor;
    const double expected = 3.14159265358979 * d * d / 4 / (std::sqrt(3.0) / 2);
    INFO("D_tar = " << d << ": " << x.cols() << " particles, expected about " << expected);
    CHECK(std::abs(x.cols() / expected - 1) < 3.0 / d);
    for (Eigen::Index i = 0; i < x.cols(); ++i) {
      REQUIRE(x(2, i) == -0.5);
      REQUIRE(x(0, i) * x(0, i) + x(1, i) * x(1, i) <= d * d / 4 * (1 + 1e-9));
    }
    CHECK(w.velocity.isZero());
  }
}

TEST_CASE("wall links: lattice neighbours once each, rest length = initial distance", "[wallgen]") {
  WallSpec s;
  s.diameter = 12;
  s.spacing = 1.1;
  const auto w = build_wall(s);
  const auto& x = w.anchor;
  std::set<std::pair<std::int64_t, std::int64_t>> seen;
  std::vector<int> degree(static_cast<std::size_t>(x.cols()), 0);
  for (std::size_t k = 0; k < w.links.size(); ++k) {
    const auto [a, b] = w.links[k];
    REQUIRE(a < b);
    REQUIRE(seen.insert({a, b}).second);
    CHECK(w.rest[k] == Approx(1.1).epsilon(1e-12));
    ++degree[static_cast<std::size_t>(a)];
    ++degree[static_cast<std::size_t>(b)];
  }
  // Every pair at distance 1.1 is linked (brute force), so interior particles have 6 links.
  std::size_t close_pairs = 0;
  for (Eigen::Index i = 0; i < x.cols(); ++i)
    for (Eigen::Index j = i + 1; j < x.cols(); ++j)
      if (std::abs((x.col(i) - x.col(j)).norm() - 1.1) < 1e-9) ++close_pairs;
  CHECK(close_pairs == w.links.size());
  Eigen::Index centre = 0;
  for (Eigen::Index i = 0; i < x.cols(); ++i)
    if (x.col(i).head<2>().norm() < x.col(centre).head<2>().norm()) centre = i;
  CHECK(degree[static_cast<std::size_t>(centre)] == 6);
}

TEST_CASE("wall jitter is seeded and keeps rest lengths equal to the initial distances", "[wallgen]") {
  WallSpec s;
  s.diameter = 8;
  s.jitter = 0.1;
  s.seed = 5;
  const auto a = build_wall(s), b = build_wall(s);
  CHECK(a.anchor == b.anchor);
  s.seed = 6;
  CHECK(build_wall(s).anchor != a.anchor);
  for (std::size_t k = 0; k < a.links.size(); ++k) {
    const auto [i, j] = a.links[k];
    CHECK(a.rest[k] == (a.anchor.col(i) - a.anchor.col(j)).norm());
  }
  CHECK((a.anchor.row(2).array() + 0.5).abs().maxCoeff() <= 0.1);
}

TEST_CASE("bad wall specifications are refused", "[wallgen]") {
  WallSpec s;
  s.diameter = -1;
  CHECK_THROWS_AS(build_wall(s), gj::InputError);
  s.diameter = std::nan("");
  CHECK_THROWS_AS(build_wall(s), gj::InputError);
  s.diameter = 10;
  s.jitter = 0.5;
  CHECK_THROWS_AS(build_wall(s), gj::InputError);
  s.jitter = 0;
  s.spacing = 0;
  CHECK_THROWS_AS(build_wall(s), gj::InputError);
}
