#include "dem/pass_view.hpp"

#include <algorithm>

namespace gj::dem {

PassView::PassView(System& s, bool spin)
    : x(s.x.data()), v(s.v.data()), w(spin ? s.w.data() : nullptr), a(s.a.data()),
      alpha(spin ? s.alpha.data() : nullptr), pair_force(s.pair_force.data()),
      pair_torque(spin ? s.pair_torque.data() : nullptr), history(s.history.data()),
      touching(s.touching.data()), active(s.active.data()), start(s.list.start.data()),
      partner(s.list.partner.data()), rstart(s.list.rstart.data()), rslot(s.list.rslot.data()),
      n_grains(s.n_grains) {}

void SlotRows::update(const System& sys) {
  if (version_ == sys.list_version) return;
  version_ = sys.list_version;
  // Each row's index at its first slot, then a running maximum: rows ascend, so a slot gets the
  // last row that starts at or before it (an empty row's start is its next row's, which is
  // written after it). Only the awake grains have rows. (A fill per row, each a short loop of
  // its own, took four times as long: docs/PERFORMANCE.md, "The pair list".)
  const auto n_slots = static_cast<std::int32_t>(sys.list.size());
  row_of_.assign(static_cast<std::size_t>(n_slots), 0);
  const std::int32_t* start = sys.list.start.data();
  for (std::size_t m = 0; m < sys.awake_grains; ++m) {
    const std::int32_t i = sys.awake[m];
    if (start[i] < n_slots) row_of_[static_cast<std::size_t>(start[i])] = i;
  }
  for (std::int32_t k = 1; k < n_slots; ++k) row_of_[k] = std::max(row_of_[k], row_of_[k - 1]);
}

void fit_pair_arrays(System& s, bool spin) {
  const auto n_pairs = static_cast<Eigen::Index>(s.list.size());
  if (s.pair_force.cols() != n_pairs) s.pair_force.setZero(4, n_pairs);
  if (spin && s.pair_torque.cols() != n_pairs) s.pair_torque.setZero(4, n_pairs);
  if (static_cast<Eigen::Index>(s.touching.size()) != n_pairs) s.touching.assign(n_pairs, 0);
}

}  // namespace gj::dem
