#pragma once
// k additions of the same increment, x <- x + d repeated k times in IEEE double arithmetic (round
// to nearest even), at the cost of a few operations per binade crossed instead of k.
//
// Within one binade [2^(e-1), 2^e) of |x| the grid spacing u is fixed, x is a multiple of u, and
// x + d rounds to x + D with D = round(d / u) u, the same for every x in the binade, as long as the
// exact sum stays in the binade and d / u is not a tie (a fractional part of exactly 1/2, where
// rounding to even depends on x). So the steps that satisfy both are taken at once, x + s D, exact
// (a multiple of u inside the binade), and the others one by one: the result is bitwise that of
// the loop. The dormant crystal (lib/dem/dormant.cpp) uses it to move grains only when their
// positions are read.
#include <cstdint>

namespace gj {

[[nodiscard]] double repeat_add(double x, double d, std::int64_t k);

}  // namespace gj
