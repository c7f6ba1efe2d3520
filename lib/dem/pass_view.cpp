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
  row_of_.resize(sys.list.size());
  const auto n_rows = static_cast<std::int64_t>(sys.awake_grains);
#pragma omp parallel for schedule(static)
  for (std::int64_t m = 0; m < n_rows; ++m) {
    const auto i = sys.awake[m];
    std::fill(row_of_.begin() + sys.list.start[i], row_of_.begin() + sys.list.start[i + 1], i);
  }
}

void fit_pair_arrays(System& s, bool spin) {
  const auto n_pairs = static_cast<Eigen::Index>(s.list.size());
  if (s.pair_force.cols() != n_pairs) s.pair_force.setZero(3, n_pairs);
  if (spin && s.pair_torque.cols() != n_pairs) s.pair_torque.setZero(3, n_pairs);
  if (static_cast<Eigen::Index>(s.touching.size()) != n_pairs) s.touching.assign(n_pairs, 0);
}

}  // namespace gj::dem
