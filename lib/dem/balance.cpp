#include "dem/balance.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace gj::dem {

std::vector<std::int64_t> equal_rows(std::int64_t n_rows, int ranges) {
  std::vector<std::int64_t> cuts(ranges + 1);
  for (int c = 0; c <= ranges; ++c) cuts[c] = n_rows * c / ranges;
  return cuts;
}

std::vector<std::int64_t> balance_rows(std::span<const std::int32_t> rows, std::span<const std::int32_t> first,
                                       std::span<const double> density, std::int64_t max_shift) {
  const auto ranges = static_cast<int>(density.size());
  if (ranges < 1 || first.size() != density.size() + 1)
    throw std::invalid_argument("balance_rows: ranges + 1 bounds and ranges densities expected");
  const auto n = static_cast<std::int64_t>(rows.size());
  // Where each old range begins in the new rows.
  std::vector<std::int64_t> at(ranges + 1);
  for (int c = 0; c <= ranges; ++c)
    at[c] = std::lower_bound(rows.begin(), rows.end(), first[c]) - rows.begin();
  at[0] = 0;
  at[ranges] = n;
  bool usable = true;
  for (const double d : density) usable = usable && std::isfinite(d) && d > 0;
  if (!usable) return at;
  double total = 0;
  for (int c = 0; c < ranges; ++c) total += density[c] * static_cast<double>(at[c + 1] - at[c]);
  std::vector<std::int64_t> cuts(ranges + 1, 0);
  cuts[ranges] = n;
  int c = 0;
  double before = 0;  // the cost of the rows before old range c
  for (int b = 1; b < ranges; ++b) {
    const double target = total * b / ranges;
    while (c < ranges - 1 && before + density[c] * static_cast<double>(at[c + 1] - at[c]) < target) {
      before += density[c] * static_cast<double>(at[c + 1] - at[c]);
      ++c;
    }
    const auto in = static_cast<std::int64_t>(std::llround((target - before) / density[c]));
    const std::int64_t cut = std::clamp(at[c] + in, at[c], at[c + 1]);
    cuts[b] = std::clamp(cut, std::max<std::int64_t>(at[b] - max_shift, cuts[b - 1]), std::min(at[b] + max_shift, n));
  }
  return cuts;
}

}  // namespace gj::dem
