#pragma once
// The force engine of one contact law, Engine<Law>: the stages of a force pass, each in a file
// of its own, composed (included by laws.cpp, which instantiates it per compiled law):
// 1. the pair slots' arrays at the list's size, and the row of each slot (pass_view.hpp);
// 2. the pairs: the distance of every slot tested at once (near_filter.hpp), then each listed
//    slot through the law (pair_contact.hpp), the forces summed per particle in slot order, on
//    one thread (pairs_serial.hpp) or several (pairs_parallel.hpp, over the ranges of
//    range_split.hpp and the flags of range_flags.hpp), bitwise the same;
// 3. the wall: each link once, then per wall particle its tether and links in a fixed order
//    (wall_forces.hpp; with several threads inside the gather of step 2);
// 4. gravity (gravity.hpp).
// With several threads, the step's integration can be handed in and run inside the pass's
// parallel region (step_and_compute); alone, it runs over the same ranges (RangeSplit::integrate).
#include <memory>

#include "core/threads.hpp"
#include "dem/engine.hpp"
#include "dem/gravity.hpp"
#include "dem/kernels.hpp"
#include "dem/pairs_parallel.hpp"
#include "dem/pairs_serial.hpp"
#include "dem/pass_view.hpp"
#include "dem/range_split.hpp"
#include "dem/wall_forces.hpp"

namespace gj::dem {

template <class Law>
class Engine final : public ForceEngine {
 public:
  Engine(Law law, Tether tether, Link link, Eigen::Vector3d gravity)
      : law_(law), wall_(tether, link), gravity_(gravity) {}
  [[nodiscard]] int history_size() const override { return Law::history_size; }
  [[nodiscard]] bool needs_spin() const override { return Law::needs_spin; }
  [[nodiscard]] RangeSplit& split() override { return split_; }

  void compute(System& s, double dt) override {
    prepare(s);
    const int threads = max_threads();
    if (threads > 1) {
      parallel_.run(law_, wall_, split_, rows_, s, dt, threads, nullptr);
    } else {
      serial_.run(law_, s, dt, rows_);
      wall_.serial(s);
    }
    add_gravity(s, gravity_);
  }

  void step_and_compute(System& s, double dt, StepWork& work) override {
    prepare(s);
    parallel_.run(law_, wall_, split_, rows_, s, dt, max_threads(), &work);
    add_gravity(s, gravity_);
  }

 private:
  void prepare(System& s) {
    fit_pair_arrays(s, Law::needs_spin);
    wall_.fit(s);
    rows_.update(s);
  }

  Law law_;
  WallForces wall_;
  Eigen::Vector3d gravity_;
  RangeSplit split_;  // the several-thread pass's ranges, remade with the list
  SlotRows rows_;
  SerialPairs<Law> serial_;
  ParallelPairs<Law> parallel_;
};

template <class Law>
std::unique_ptr<ForceEngine> make_engine_for(const Law& law, const DemParams::Resolved& p) {
  return std::make_unique<Engine<Law>>(law, Tether{p.kp, p.eta_p}, Link{p.kp, p.eta_p}, p.gravity);
}

}  // namespace gj::dem
