#pragma once
// Load balance of the several-thread force pass (range_split.hpp): where to cut the awake grains'
// rows into one contiguous range per thread. Rows cost unequal time (a row in the flow has
// contacts, one in the crystal above only pairs apart), and what they cost shifts as the jet
// goes by, so each split is made from the time each range of the last split took. Where the
// cuts fall changes no result (the pass is bitwise the same for any split), only the speed.
#include <cstdint>
#include <span>
#include <vector>

namespace gj::dem {

// rows: the awake grains' indices, ascending (the rows of the force pass). The last split's
// ranges held the grains with indices in [first[c], first[c + 1]) (first: ranges + 1 entries,
// ascending) and spent density[c] seconds per row. Returns ranges + 1 cuts (entries of rows, 0
// first and rows.size() last) such that every range costs about the same, each row costing the
// density of the old range that holds it; each cut moves at most max_shift rows from where the
// old cut falls in `rows` (timings are noisy). Without a usable density (zero, negative, not
// finite) the old cuts are kept where they fall.
std::vector<std::int64_t> balance_rows(std::span<const std::int32_t> rows, std::span<const std::int32_t> first,
                                       std::span<const double> density, std::int64_t max_shift);

// The same number of rows in each of `ranges` ranges.
std::vector<std::int64_t> equal_rows(std::int64_t n_rows, int ranges);

}  // namespace gj::dem
