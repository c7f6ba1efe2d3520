#include "dem/scatter.hpp"

#include "dem/integrate.hpp"

namespace gj::dem {

void Scattering::count(const System& s) {
  in_flight_ = 0;
  for (Eigen::Index i = 0; i < s.n_grains; ++i) in_flight_ += s.active[i] != 0;
}

bool Scattering::scatter(System& s, const std::vector<std::int32_t>& leaving) {
  bool from_dormant = false;
  for (const auto i : leaving) {
    s.active[i] = 0;
    s.state[i] = 1;
    if (s.dormant[i]) {
      s.dormant[i] = 0;
      from_dormant = true;
    }
    --in_flight_;
    records_.push_back({s.input_index[static_cast<std::size_t>(i)], s.time, s.x.col(i), s.v.col(i)});
    freeze(s, i);
  }
  return from_dormant;
}

std::vector<ScatterRecord> Scattering::take() {
  std::vector<ScatterRecord> out;
  out.swap(records_);
  return out;
}

}  // namespace gj::dem
