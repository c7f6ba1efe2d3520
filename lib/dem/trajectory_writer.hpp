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
  TrajectoryWriter(io::OutputFile& out, const System& s, bool virial, bool virial_wall, bool float32, bool reopen)
      : out_(out), virial_(virial), virial_wall_(virial_wall) {
    const auto ng = static_cast<hsize_t>(s.n_grains), nw = static_cast<hsize_t>(s.n_wall);
    const h5::Storage fs = float32 ? h5::Storage::f32 : h5::Storage::f64;
    hid_t root = out.root();
    if (reopen) {
      h5::Handle g = h5::open_group(root, "particles/grains");
      pos_ = io::TimeElement::open(g, "position");
      vel_ = io::TimeElement::open(g, "velocity");
      if (s.has_spin) spin_ = io::TimeElement::open(g, "angular_velocity");
      state_ = io::TimeElement::open(g, "state");
      if (virial) vir_ = io::TimeElement::open(g, "virial");
      if (nw) {
        h5::Handle w = h5::open_group(root, "particles/wall");
        wpos_ = io::TimeElement::open(w, "position");
        wvel_ = io::TimeElement::open(w, "velocity");
      }
      h5::Handle o = h5::open_group(root, "observables");
      ke_ = io::TimeElement::open(o, "kinetic_energy");
      wke_ = io::TimeElement::open(o, "wall_kinetic_energy");
      contacts_ = io::TimeElement::open(o, "contacts");
      overlap_ = io::TimeElement::open(o, "max_overlap");
      force_ = io::TimeElement::open(o, "target_force");
      flight_ = io::TimeElement::open(o, "in_flight");
      sc_id_ = h5::Appendable::open(root, "scattered/id", h5::native_type<std::int64_t>());
      sc_time_ = h5::Appendable::open(root, "scattered/time", h5::native_type<double>());
      sc_pos_ = h5::Appendable::open(root, "scattered/position", h5::native_type<double>());
      sc_vel_ = h5::Appendable::open(root, "scattered/velocity", h5::native_type<double>());
      return;
    }
    h5::Handle g = out.create_particles("grains");
    pos_ = io::TimeElement(g, "position", {ng, 3}, fs);
    vel_ = io::TimeElement(g, "velocity", {ng, 3}, fs);
    if (s.has_spin) spin_ = io::TimeElement(g, "angular_velocity", {ng, 3}, fs);
    state_ = io::TimeElement(g, "state", {ng}, h5::Storage::i8);
    if (virial) vir_ = io::TimeElement(g, "virial", {ng, 3, 3}, fs);
    if (nw) {
      h5::Handle w = out.create_particles("wall");
      wpos_ = io::TimeElement(w, "position", {nw, 3}, fs);
      wvel_ = io::TimeElement(w, "velocity", {nw, 3}, fs);
    }
    h5::Handle o = h5::create_group(root, "observables");
    ke_ = io::TimeElement(o, "kinetic_energy", {});
    wke_ = io::TimeElement(o, "wall_kinetic_energy", {});
    contacts_ = io::TimeElement(o, "contacts", {}, h5::Storage::i64);
    overlap_ = io::TimeElement(o, "max_overlap", {});
    force_ = io::TimeElement(o, "target_force", {3});
    flight_ = io::TimeElement(o, "in_flight", {}, h5::Storage::i64);
    h5::Handle sc = h5::create_group(root, "scattered");
    sc_id_ = h5::Appendable(sc, "id", {}, h5::Storage::i64, h5::native_type<std::int64_t>(), false, 1024);
    sc_time_ = h5::Appendable(sc, "time", {}, h5::Storage::f64, h5::native_type<double>(), false, 1024);
    sc_pos_ = h5::Appendable(sc, "position", {3}, h5::Storage::f64, h5::native_type<double>(), false, 1024);
    sc_vel_ = h5::Appendable(sc, "velocity", {3}, h5::Storage::f64, h5::native_type<double>(), false, 1024);
  }

  // The frame is copied here (a few milliseconds) and written by the background thread while
  // the run steps on; drain() waits for it.
  void frame(const Simulation& sim) {
    const System& s = sim.system();
    auto f = std::make_shared<Frame>();
    f->step = s.step;
    f->time = s.time;
    const Eigen::Index ng = s.n_grains;
    f->x = s.x.leftCols(ng);
    f->v = s.v.leftCols(ng);
    if (s.has_spin) f->w = s.w.leftCols(ng);
    f->state = s.state;
    if (virial_) f->virial = grain_virial(s, virial_wall_);
    f->wall_x = s.x.rightCols(s.n_wall);
    f->wall_v = s.v.rightCols(s.n_wall);
    f->ke = sim.grain_kinetic_energy();
    f->wke = sim.wall_kinetic_energy();
    f->contacts = s.contacts;
    f->flight = sim.in_flight();
    f->max_overlap = s.max_overlap;
    f->target_force = s.target_force;
    f->spin = s.has_spin;
    auto r = take_scattered();
    bg_.submit([this, f, r] {
      write(*r);
      write(*f);
    });
  }

  // Scattering records wait here and go with the next frame (or drain()): one task per frame,
  // so the queue never fills while a frame is being compressed.
  void scattered(std::vector<ScatterRecord>&& recs) {
    pending_.insert(pending_.end(), recs.begin(), recs.end());
  }

  // Waits until everything handed over is in the file (before anyone else touches it); rethrows
  // a failed write.
  void drain() {
    if (!pending_.empty()) {
      auto r = take_scattered();
      bg_.submit([this, r] { write(*r); });
    }
    bg_.drain();
  }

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

  std::shared_ptr<std::vector<ScatterRecord>> take_scattered() {
    auto r = std::make_shared<std::vector<ScatterRecord>>();
    r->swap(pending_);
    return r;
  }

  // (on the background thread)
  void write(const std::vector<ScatterRecord>& recs) {
    h5::quiet();
    for (const auto& rec : recs) {
      sc_id_.append(&rec.id);
      sc_time_.append(&rec.time);
      sc_pos_.append(rec.position.data());
      sc_vel_.append(rec.velocity.data());
    }
  }

  void write(const Frame& f) {
    h5::quiet();
    const std::int64_t st = f.step;
    const double t = f.time;
    pos_.append(st, t, f.x.data());
    vel_.append(st, t, f.v.data());
    if (f.spin) spin_.append(st, t, f.w.data());
    state_.append(st, t, f.state.data());
    if (virial_) vir_.append(st, t, f.virial.data());
    if (f.wall_x.cols() > 0) {
      wpos_.append(st, t, f.wall_x.data());
      wvel_.append(st, t, f.wall_v.data());
    }
    ke_.append(st, t, &f.ke);
    wke_.append(st, t, &f.wke);
    contacts_.append(st, t, &f.contacts);
    overlap_.append(st, t, &f.max_overlap);
    force_.append(st, t, f.target_force.data());
    flight_.append(st, t, &f.flight);
  }

  io::OutputFile& out_;
  bool virial_, virial_wall_;
  io::TimeElement pos_, vel_, spin_, state_, vir_, wpos_, wvel_;
  io::TimeElement ke_, wke_, contacts_, overlap_, force_, flight_;
  h5::Appendable sc_id_, sc_time_, sc_pos_, sc_vel_;
  std::vector<ScatterRecord> pending_;  // scattered since the last frame (stepping thread)
  io::Background bg_;  // last: stopped (drained) before the elements it writes to go
};

}  // namespace gj::dem
