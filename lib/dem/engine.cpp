#include "dem/engine.hpp"

#include <stdexcept>

#include "dem/laws.hpp"

namespace gj::dem {

// The law of p.normal and p.tangential (laws.cpp lists the compiled combinations).
std::unique_ptr<ForceEngine> make_engine(const DemParams::Resolved& p) { return contact_model(p)->engine(p); }

Eigen::Matrix<double, 9, Eigen::Dynamic> grain_virial(const System& s, bool with_wall) {
  if (!s.pair_records) throw std::logic_error("grain_virial: the pair passes keep no pair forces (System::pair_records)");
  const Eigen::Index ng = s.n_grains;
  const auto& L = s.list;
  Eigen::Matrix<double, 9, Eigen::Dynamic> w = Eigen::Matrix<double, 9, Eigen::Dynamic>::Zero(9, ng);
  // F^ji (x) r^ji = F^ij (x) r^ij: both particles of a pair get the same half.
  auto half = [&](std::int32_t k, Eigen::Index i, Eigen::Index j) {
    const Eigen::Vector3d f = s.pair_force.col(k).head<3>(), r = s.x.col(i) - s.x.col(j);
    Eigen::Matrix<double, 9, 1> m;
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < 3; ++b) m[3 * a + b] = 0.5 * f[a] * r[b];
    return m;
  };
#pragma omp parallel for schedule(static)
  for (Eigen::Index p = 0; p < ng; ++p) {
    // Only pairs in contact carry a force (the others' slots hold nothing meaningful: System).
    for (auto k = L.start[p]; k < L.start[p + 1]; ++k)
      if (s.touching[k] && (with_wall || L.partner[k] < ng)) w.col(p) += half(k, p, L.partner[k]);
    for (auto m = L.rstart[p]; m < L.rstart[p + 1]; ++m) {
      const auto k = L.rslot[m];
      if (!s.touching[k]) continue;
      // p is the partner j of pair k; its owner i is the row that holds slot k.
      const auto i = static_cast<Eigen::Index>(
          std::upper_bound(L.start.begin(), L.start.end(), k) - L.start.begin() - 1);
      w.col(p) += half(k, i, p);
    }
  }
  return w;
}

}  // namespace gj::dem
