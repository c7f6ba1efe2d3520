#pragma once
// The force computation, chosen once per run: a template over the contact law (normal law,
// tangential law; engine_impl.hpp), compiled for each combination of laws.cpp's registry and
// called through one virtual function per step, so the inner loops carry no branches on the
// model.
#include <cstdint>
#include <memory>

#include "dem/params.hpp"
#include "dem/range_split.hpp"
#include "dem/system.hpp"

namespace gj::dem {

// One step's integration, handed by Simulation::step to ForceEngine::step_and_compute, which
// calls it from inside its parallel region.
class StepWork {
 public:
  virtual ~StepWork() = default;
  // Steps entries [m0, m1) of System::awake, on thread `thread` of the team.
  virtual void integrate(std::int64_t m0, std::int64_t m1, int thread) = 0;
  // Moves share `thread` of `team` of the dormant grains.
  virtual void dormant(int thread, int team) = 0;
};

class ForceEngine {
 public:
  virtual ~ForceEngine() = default;
  // Forces at the current (x, v, w): fills s.a (and s.alpha), s.pair_force (and pair_torque),
  // the contact springs, and s.contacts, s.max_overlap, s.target_force.
  virtual void compute(System& s, double dt) = 0;
  // Several threads, the pair list unchanged since the last compute(): the step's integration
  // and then the forces, as compute() would give them, in one parallel region. Each thread
  // integrates the particles whose rows it owns and goes on to those rows, waiting only where
  // a row reaches a partner of another thread (pairs_parallel.hpp). The caller has swapped the
  // integrator's buffers, so `work` writes the new state into s.x, s.v, s.w and zeroes s.a and
  // s.alpha for the force pass.
  virtual void step_and_compute(System& s, double dt, StepWork& work) = 0;
  // The ranges of rows of the several-thread force pass, which the step's integration alone
  // (a pair-list build may follow before compute()) shares: RangeSplit::integrate.
  [[nodiscard]] virtual RangeSplit& split() = 0;
  [[nodiscard]] virtual int history_size() const = 0;
  [[nodiscard]] virtual bool needs_spin() const = 0;
};

std::unique_ptr<ForceEngine> make_engine(const DemParams::Resolved& p);

// The contact virial of each grain, W_i = (1/2) sum_j F^ij (x) r^ij (row = force component),
// from the pair forces of the last compute(): 9 x n_grains, row-major 3x3 per grain.
// with_wall = false leaves the grain-wall contacts out (only grain pairs). Throws
// std::logic_error where the passes keep no pair forces (System::pair_records).
Eigen::Matrix<double, 9, Eigen::Dynamic> grain_virial(const System& s, bool with_wall = true);

}  // namespace gj::dem
