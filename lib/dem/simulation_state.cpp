#include "dem/simulation.hpp"

// What callers read of a run (energies, momentum) and what a checkpoint stores and puts back.

namespace gj::dem {

double Simulation::grain_kinetic_energy() const {
  double e = 0;
  for (Eigen::Index i = 0; i < s_.n_grains; ++i) {
    if (!s_.active[i]) continue;
    e += 0.5 * kMass * s_.v.col(i).squaredNorm();
    if (s_.has_spin) e += 0.5 * kInertia * s_.w.col(i).squaredNorm();
  }
  return e;
}

double Simulation::wall_kinetic_energy() const {
  double e = 0;
  for (Eigen::Index i = s_.n_grains; i < s_.size(); ++i) e += 0.5 * kMass * s_.v.col(i).squaredNorm();
  return e;
}

Eigen::Vector3d Simulation::grain_momentum() const {
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  for (Eigen::Index i = 0; i < s_.n_grains; ++i)
    if (s_.active[i]) p += kMass * s_.v.col(i);
  return p;
}

void Simulation::contact_history(std::vector<std::array<std::int32_t, 2>>& pairs,
                                 std::vector<double>& springs) const {
  pairs.clear();
  springs.clear();
  const int h = engine_->history_size();
  const auto& L = s_.list;
  for (Eigen::Index i = 0; i < s_.n_grains; ++i)
    for (auto k = L.start[i]; k < L.start[i + 1]; ++k) {
      if (!s_.touching[k]) continue;  // (no spring: System)
      const double* sp = h ? &s_.history[static_cast<std::size_t>(k) * history_stride(h)] : nullptr;
      bool nonzero = false;
      for (int c = 0; c < h; ++c) nonzero |= sp[c] != 0;
      if (!nonzero) continue;
      pairs.push_back({static_cast<std::int32_t>(i), L.partner[k]});
      springs.insert(springs.end(), sp, sp + h);
    }
}

void Simulation::restore(const std::vector<std::array<std::int32_t, 2>>& pairs,
                         const std::vector<double>& springs) {
  // A list holding exactly the checkpointed pairs, then remapped onto a fresh list. The pairs
  // come sorted by (i, j) (demrun checks), so pair m is slot m and its springs go there.
  const int h = engine_->history_size();
  s_.list = list_of_pairs(s_.size(), pairs);
  ++s_.list_version;
  const auto stride = static_cast<std::size_t>(history_stride(h));
  s_.history.assign(pairs.size() * stride, 0.0);
  for (std::size_t m = 0; m < pairs.size(); ++m)
    std::copy_n(springs.data() + m * static_cast<std::size_t>(h), h, s_.history.data() + m * stride);
  s_.touching.assign(pairs.size(), 1);  // the checkpointed pairs were in contact
  // Their forces are recomputed by the next step; until then no slot may hold a stale one.
  s_.pair_force.setZero(4, static_cast<Eigen::Index>(pairs.size()));
  if (s_.has_spin) s_.pair_torque.setZero(4, static_cast<Eigen::Index>(pairs.size()));
  scattering_.count(s_);
  for (Eigen::Index i = 0; i < s_.n_grains; ++i)
    if (!s_.active[i]) freeze(s_, i);
  rebuild_list();  // forces and accelerations come from the checkpoint: no recompute
}

}  // namespace gj::dem
