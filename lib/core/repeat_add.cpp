#include "core/repeat_add.hpp"

#include <cmath>
#include <limits>

namespace gj {

double repeat_add(double x, double d, std::int64_t k) {
  if (k <= 0) return x;
  // A zero increment changes x at most once (-0 + 0 = +0); a non-finite x or d stays so.
  if (d == 0 || !std::isfinite(x) || !std::isfinite(d)) return x + d;
  constexpr double kTiny = 0x1p-1000;  // below it (subnormal spacing near): one by one
  while (k > 0) {
    const double a = std::fabs(x);
    int e = 0;
    std::frexp(a, &e);  // a in [2^(e-1), 2^e)
    if (!(a >= kTiny) || e >= std::numeric_limits<double>::max_exponent) {
      x += d;
      --k;
      continue;
    }
    const double u = std::ldexp(1.0, e - std::numeric_limits<double>::digits);  // the spacing there
    const double r = std::fabs(d) / u;  // exact (a power of two)
    // |d| at or above 2^53 spacings, beyond the binade's width: the addition leaves it (and the
    // counts below would not fit in 64 bits)
    if (!(r < 0x1p53)) {
      x += d;
      --k;
      continue;
    }
    const double whole = std::floor(r);
    if (r - whole == 0.5) {  // a tie: the rounding depends on x
      x += d;
      --k;
      continue;
    }
    const auto m = static_cast<std::int64_t>(std::fabs((x + d) - x) / u);  // |D| / u: the grid steps per addition
    if (m == 0) return x;  // d is below half a spacing: x never moves (and cannot leave the binade)
    // How many additions keep the exact sum in the binade: towards zero, |x| - i |D| - |d| >= 2^(e-1);
    // away from it, |x| + i |D| + |d| < 2^e (in units of u, with n the distance to that edge).
    const bool towards_zero = (d < 0) != (x < 0);
    std::int64_t s = 0;
    if (towards_zero) {
      const auto n = static_cast<std::int64_t>((a - std::ldexp(1.0, e - 1)) / u);
      const auto c = static_cast<std::int64_t>(std::ceil(r));
      if (n >= c) s = (n - c) / m + 1;
    } else {
      const auto n = static_cast<std::int64_t>((std::ldexp(1.0, e) - a) / u);
      const auto f = static_cast<std::int64_t>(whole);
      if (n - f - 1 >= 0) s = (n - f - 1) / m + 1;
    }
    if (s > k) s = k;
    if (s > 0) {
      x += static_cast<double>(s) * ((x + d) - x);  // exact: a multiple of u inside the binade
      k -= s;
    }
    if (k > 0) {  // the addition that leaves the binade (or reaches its edge), as the loop does it
      x += d;
      --k;
    }
  }
  return x;
}

}  // namespace gj
