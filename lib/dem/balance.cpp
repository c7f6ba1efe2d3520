#include "dem/balance.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>

namespace gj::dem {

std::vector<std::int64_t> equal_rows(std::int64_t n_rows, int chunks) {
  std::vector<std::int64_t> cuts(chunks + 1);
  for (int c = 0; c <= chunks; ++c) cuts[c] = n_rows * c / chunks;
  return cuts;
}

std::vector<std::int64_t> balance_rows(std::span<const std::int32_t> rows, std::span<const std::int32_t> first,
                                       std::span<const double> density, std::int64_t max_shift) {
  const auto chunks = static_cast<int>(density.size());
  if (chunks < 1 || first.size() != density.size() + 1)
    throw std::invalid_argument("balance_rows: chunks + 1 bounds and chunks densities expected");
  const auto n = static_cast<std::int64_t>(rows.size());
  // Where each old range begins in the new rows.
  std::vector<std::int64_t> at(chunks + 1);
  for (int c = 0; c <= chunks; ++c)
    at[c] = std::lower_bound(rows.begin(), rows.end(), first[c]) - rows.begin();
  at[0] = 0;
  at[chunks] = n;
  bool usable = true;
  for (const double d : density) usable = usable && std::isfinite(d) && d > 0;
  if (!usable) return at;
  double total = 0;
  for (int c = 0; c < chunks; ++c) total += density[c] * static_cast<double>(at[c + 1] - at[c]);
  std::vector<std::int64_t> cuts(chunks + 1, 0);
  cuts[chunks] = n;
  int c = 0;
  double before = 0;  // the cost of the rows before old range c
  for (int b = 1; b < chunks; ++b) {
    const double target = total * b / chunks;
    while (c < chunks - 1 && before + density[c] * static_cast<double>(at[c + 1] - at[c]) < target) {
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
