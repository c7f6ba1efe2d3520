#pragma once
// demrun's trajectory writer: every frame and scattering event as H5MD time-dependent elements
// (docs/FORMAT.md), written on a background thread while the run steps on.
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

#include "dem/simulation.hpp"
#include "io/background.hpp"
#include "io/h5md.hpp"

namespace gj::dem {

// Everything written per frame and per scattering event, as H5MD time-dependent elements.
class TrajectoryWriter {
 public:
  // Creates the elements (fresh run) or reopens them (resume).
  TrajectoryWriter(io::OutputFile& out, const System& s, bool virial, bool virial_wall, bool float32,
                   bool reopen);

  // The frame is copied here (a few milliseconds) and written by the background thread while
  // the run steps on; drain() waits for it.
  void frame(const Simulation& sim);

  // Scattering records wait here and go with the next frame (or drain()): one task per frame,
  // so the queue never fills while a frame is being compressed.
  void scattered(std::vector<ScatterRecord>&& recs) {
    pending_.insert(pending_.end(), recs.begin(), recs.end());
  }

  // Waits until everything handed over is in the file (before anyone else touches it); rethrows
  // a failed write.
  void drain();

 private:
  struct Frame {
    std::int64_t step = 0, contacts = 0, flight = 0;
    double time = 0, ke = 0, wke = 0, max_overlap = 0;
    Eigen::Matrix3Xd x, v, w, wall_x, wall_v;
    Eigen::Matrix<double, 9, Eigen::Dynamic> virial;
    std::vector<std::int8_t> state;
    Eigen::Vector3d target_force;
    bool spin = false;
  };

  std::shared_ptr<std::vector<ScatterRecord>> take_scattered();
  // (on the background thread)
  void write(const std::vector<ScatterRecord>& recs);
  void write(const Frame& f);

  bool virial_, virial_wall_;
  io::TimeElement pos_, vel_, spin_, state_, vir_, wpos_, wvel_;
  io::TimeElement ke_, wke_, contacts_, overlap_, force_, flight_;
  h5::Appendable sc_id_, sc_time_, sc_pos_, sc_vel_;
  std::vector<ScatterRecord> pending_;  // scattered since the last frame (stepping thread)
  io::Background bg_;  // last: stopped (drained) before the elements it writes to go
};

}  // namespace gj::dem
