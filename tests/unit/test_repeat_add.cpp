// gj::repeat_add: k additions of one increment, bitwise those of the loop (core/repeat_add.hpp).
#include <catch2/catch.hpp>

#include <cmath>
#include <cstring>
#include <random>

#include "core/repeat_add.hpp"

namespace {
double loop_add(double x, double d, std::int64_t k) {
  for (std::int64_t i = 0; i < k; ++i) x += d;
  return x;
}
bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
}  // namespace

TEST_CASE("repeat_add: bitwise the loop, across binades, zero and ties", "[repeat_add]") {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int checked = 0, crossings = 0;
  for (int trial = 0; trial < 20000; ++trial) {
    // Starts from 1e-3 to 300 of either sign, increments from 1e-7 to 1 of either sign (the
    // jet's dt u0 is 0.002), up to 3000 additions: many runs cross binade edges and zero.
    const double x = (unit(rng) < 0.5 ? -1 : 1) * std::pow(10.0, -3 + 5.5 * unit(rng));
    const double d = (unit(rng) < 0.5 ? -1 : 1) * std::pow(10.0, -7 + 7 * unit(rng));
    const auto k = static_cast<std::int64_t>(unit(rng) * 3000);
    const double want = loop_add(x, d, k);
    const double got = gj::repeat_add(x, d, k);
    INFO("x = " << x << ", d = " << d << ", k = " << k);
    REQUIRE(same_bits(got, want));
    int ex = 0, ew = 0;
    std::frexp(x, &ex);
    std::frexp(want, &ew);
    crossings += ex != ew || (x < 0) != (want < 0);
    ++checked;
  }
  CHECK(checked == 20000);
  CHECK(crossings > 2000);  // the binade edges were exercised
}

TEST_CASE("repeat_add: the jet's own case, edges, ties and special values", "[repeat_add]") {
  const double d = 0.002 * (1.5 * -1.0 - 0.5 * -1.0);  // AB2's dt (3/2 u - 1/2 u), u = -1
  for (const double x : {200.0, 128.0, 128.0 + 0x1p-45, 64.0 + 0.001, 0.3, 0.001, -0.001, 1e-300})
    for (const std::int64_t k : {0, 1, 2, 499, 500, 100000}) {
      INFO("x = " << x << ", k = " << k);
      CHECK(same_bits(gj::repeat_add(x, d, k), loop_add(x, d, k)));
    }
  // A tie: d = 1.5 spacings of the binade [1, 2) rounds to even, differently from x to x.
  const double u = 0x1p-52, tie = 1.5 * u;
  for (const double x : {1.0, 1.0 + u, 1.0 + 2 * u, 1.75})
    for (const std::int64_t k : {1, 2, 3, 1000}) CHECK(same_bits(gj::repeat_add(x, tie, k), loop_add(x, tie, k)));
  // An increment too small to move x.
  CHECK(same_bits(gj::repeat_add(1.0, 1e-17, 1000000000), 1.0));
  // Zero increments: -0 + 0 = +0 once; -0 + -0 stays -0.
  CHECK(same_bits(gj::repeat_add(-0.0, 0.0, 5), 0.0));
  CHECK(same_bits(gj::repeat_add(-0.0, -0.0, 5), -0.0));
  CHECK(same_bits(gj::repeat_add(3.0, 0.0, 5), 3.0));
  CHECK(std::isnan(gj::repeat_add(std::nan(""), 1.0, 3)));
  CHECK(gj::repeat_add(HUGE_VAL, -1.0, 3) == HUGE_VAL);
  // A billion steps in a few operations per binade.
  const double far = gj::repeat_add(0.0, 1e-9, 1000000000);
  CHECK(std::fabs(far - 1.0) < 1e-6);
}
