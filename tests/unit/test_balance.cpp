// The load balance of the several-thread force pass (dem/balance.hpp): where the rows are cut.
#include <catch2/catch.hpp>

#include <cmath>
#include <numeric>
#include <stdexcept>
#include <vector>

#include "dem/balance.hpp"

using gj::dem::balance_rows;
using gj::dem::equal_rows;

namespace {
std::vector<std::int32_t> iota_rows(int n, int from = 0) {
  std::vector<std::int32_t> r(n);
  std::iota(r.begin(), r.end(), from);
  return r;
}
}  // namespace

TEST_CASE("balance: equal counts without timings", "[balance]") {
  CHECK(equal_rows(10, 2) == std::vector<std::int64_t>{0, 5, 10});
  CHECK(equal_rows(10, 3) == std::vector<std::int64_t>{0, 3, 6, 10});
  CHECK(equal_rows(0, 2) == std::vector<std::int64_t>{0, 0, 0});
}

TEST_CASE("balance: cuts fall where the timed cost is halved", "[balance]") {
  const auto rows = iota_rows(100);  // grains 0..99, one row each
  const std::vector<std::int32_t> first{0, 50, 100};
  // Equal densities: the cut stays in the middle.
  CHECK(balance_rows(rows, first, std::vector<double>{1.0, 1.0}, 100) == std::vector<std::int64_t>{0, 50, 100});
  // Rows of the first half cost three times as much: 50 * 3 + 50 * 1 = 200, half of it in the
  // first 33 rows (99) or 34 (102): the nearest is 33.
  CHECK(balance_rows(rows, first, std::vector<double>{3.0, 1.0}, 100) == std::vector<std::int64_t>{0, 33, 100});
  // ... and the other way round: 150 + 50 in the first half = 100 at row 50 + 50 / 3 ≈ 67.
  CHECK(balance_rows(rows, first, std::vector<double>{1.0, 3.0}, 100) == std::vector<std::int64_t>{0, 67, 100});
  // Three ranges, the middle one dear: 30 + 40 * 2 + 30 = 140, thirds at 46.7 and 93.3.
  const std::vector<std::int32_t> first3{0, 30, 70, 100};
  CHECK(balance_rows(rows, first3, std::vector<double>{1.0, 2.0, 1.0}, 100) ==
        std::vector<std::int64_t>{0, 38, 62, 100});
}

TEST_CASE("balance: a cut moves at most max_shift rows from where the old one falls", "[balance]") {
  const auto rows = iota_rows(100);
  const std::vector<std::int32_t> first{0, 50, 100};
  CHECK(balance_rows(rows, first, std::vector<double>{3.0, 1.0}, 10) == std::vector<std::int64_t>{0, 40, 100});
  CHECK(balance_rows(rows, first, std::vector<double>{1.0, 3.0}, 10) == std::vector<std::int64_t>{0, 60, 100});
}

TEST_CASE("balance: the old cut is found by grain index in a changed list", "[balance]") {
  // A new list of grains 10..109 (ten left, ten woke): the old cut at grain 50 is row 40.
  const auto rows = iota_rows(100, 10);
  const std::vector<std::int32_t> first{0, 50, 200};
  CHECK(balance_rows(rows, first, std::vector<double>{1.0, 1.0}, 100) == std::vector<std::int64_t>{0, 50, 100});
  // Without usable timings the old cut is kept where it falls.
  CHECK(balance_rows(rows, first, std::vector<double>{0.0, 1.0}, 100) == std::vector<std::int64_t>{0, 40, 100});
  CHECK(balance_rows(rows, first, std::vector<double>{1.0, std::nan("")}, 100) == std::vector<std::int64_t>{0, 40, 100});
  // Every row in the first old range: the cut halves them.
  const std::vector<std::int32_t> all_first{0, 500, 1000};
  CHECK(balance_rows(rows, all_first, std::vector<double>{2.0, 5.0}, 100) == std::vector<std::int64_t>{0, 50, 100});
}

TEST_CASE("balance: bad shapes are refused", "[balance]") {
  const auto rows = iota_rows(10);
  CHECK_THROWS_AS(balance_rows(rows, std::vector<std::int32_t>{0, 10}, std::vector<double>{1.0, 1.0}, 5),
                  std::invalid_argument);
}
