#pragma once
// The state of a DEM run: grains then wall particles in one index space (grains [0, n_grains),
// wall [n_grains, n)), 3 x n column arrays, the pair list with its per-contact history, and the
// previous-step arrays of the integrator. Spin arrays exist only when the contact law needs them.
#include <cstdint>
#include <utility>
#include <vector>

#include <Eigen/Core>

#include "core/uninit.hpp"
#include "core/wall.hpp"
#include "dem/neighbor.hpp"

namespace gj::dem {

// The doubles a pair slot takes in System::history for a law whose contact state is h doubles:
// a 3-vector spring gets a fourth double of padding, so that each slot's record is written by
// one store (pass_view.hpp, get4 and put4).
constexpr int history_stride(int h) { return h == 3 ? 4 : h; }

// The wall as the force loop reads it: the run's gj::Wall (anchor, links and rest lengths,
// wall-local indices) and, derived from its links, per wall particle its links in a fixed order:
// (link index, +1 if it is links[k][0] else -1), those of particle q in [lstart[q], lstart[q + 1]).
struct WallTopology : Wall {
  std::vector<std::int32_t> lstart;
  std::vector<std::pair<std::int32_t, int>> lentries;
  WallTopology() { index(); }
  explicit WallTopology(Wall wall) : Wall(std::move(wall)) { index(); }

 private:
  void index();  // builds lstart/lentries from links
};

struct System {
  Eigen::Index n_grains = 0, n_wall = 0;
  Eigen::Matrix3Xd x, v;              // positions, velocities
  Eigen::Matrix3Xd a, a_prev, v_prev; // accelerations now and one step ago; v one step ago
  bool has_spin = false;
  Eigen::Matrix3Xd w, alpha, alpha_prev;  // spins and angular accelerations (has_spin only; w zero for the wall)
  std::vector<char> active;           // grains in flight and all wall particles
  std::vector<std::int8_t> state;     // grains: 0 in flight, 1 scattered
  // Grains riding with the undisturbed incoming crystal (see Simulation: they move rigidly and
  // are left out of the pair list and the force loop until the disturbance comes near).
  std::vector<char> dormant;
  // Each grain's index in the run's input (jetgen's order), which frames, scattering records and
  // checkpoints use: the Simulation renumbers the grains now and then to keep those in flight
  // together in memory (Simulation::set_renumbering), so grain i here is grain input_index[i]
  // there. Wall particles are never renumbered.
  std::vector<std::int32_t> input_index;
  // The awake particles, ascending: grains in flight and not dormant (the first awake_grains),
  // then the wall. Refreshed at every pair-list build; a grain that scatters in between stays
  // listed (inactive) until the next build.
  std::vector<std::int32_t> awake;
  std::size_t awake_grains = 0;
  WallTopology wall;

  PairList list;
  // The contact state of each pair slot. history, pair_force and pair_torque hold values only in
  // the slots whose touching flag is set; the others are left unwritten (a list build would
  // otherwise write zeros over the ~90 % of its slots that are apart, a step over each pair that
  // parts) and must not be read.
  // history_size doubles per pair (the tangential springs), history_stride(history_size) apart
  std::vector<double, UninitAllocator<double>> history;
  // Rows 0-2: the force on i of each listed pair; row 3 is padding (pass_view.hpp, put4).
  Eigen::Matrix4Xd pair_force;
  Eigen::Matrix4Xd pair_torque;       // the torque on i (= on j) of each pair, likewise (has_spin only)
  // Whether every pair pass keeps each contact's force and torque in its slot (pair_force,
  // pair_torque), which only the contact virial reads (grain_virial). The several-thread pass
  // keeps them whatever this says (its gather reads them); the one-thread pass and the list
  // builds skip them where it is clear, and after a one-thread pass they then hold nothing
  // meaningful. demrun clears it unless its frames carry the virial.
  bool pair_records = true;
  std::vector<char> touching;         // per pair slot: in contact at the last force computation
  std::int64_t list_version = 0;      // changes whenever `list` (hence `awake`) is replaced

  std::int64_t step = 0;
  double time = 0;
  bool has_previous_step = false;     // AB2: a_prev and v_prev hold the previous step

  // Per-step diagnostics from the force computation.
  std::int64_t contacts = 0;
  double max_overlap = 0;
  std::int64_t gathered = 0;  // several threads: awake particles summed from their slots (pairs_parallel.hpp)
  Eigen::Vector3d target_force = Eigen::Vector3d::Zero();  // force of the grains on the wall

  [[nodiscard]] Eigen::Index size() const { return n_grains + n_wall; }
  [[nodiscard]] Eigen::Index in_flight() const;
};

// The first `cols` columns of m (entries of v) as the files hold them: the grains' in the input's
// order (System::input_index: column k here is column index[k] there), any after them (the wall's)
// as they are. Frames and checkpoints write through these.
template <int Rows>
Eigen::Matrix<double, Rows, Eigen::Dynamic> in_input_order(const Eigen::Matrix<double, Rows, Eigen::Dynamic>& m,
                                                           const std::vector<std::int32_t>& index, Eigen::Index cols) {
  Eigen::Matrix<double, Rows, Eigen::Dynamic> out(m.rows(), cols);
  const auto ng = static_cast<Eigen::Index>(index.size());
  for (Eigen::Index k = 0; k < ng; ++k) out.col(index[static_cast<std::size_t>(k)]) = m.col(k);
  out.rightCols(cols - ng) = m.middleCols(ng, cols - ng);
  return out;
}
template <class T, class Alloc>
std::vector<T, Alloc> in_input_order(const std::vector<T, Alloc>& v, const std::vector<std::int32_t>& index) {
  std::vector<T, Alloc> out(v);
  for (std::size_t k = 0; k < index.size(); ++k) out[static_cast<std::size_t>(index[k])] = v[k];
  return out;
}

}  // namespace gj::dem
