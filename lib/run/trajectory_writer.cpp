#include "run/trajectory_writer.hpp"

#include "core/threads.hpp"

namespace gj::dem {

TrajectoryWriter::TrajectoryWriter(io::OutputFile& out, const System& s, bool virial, bool virial_wall,
                                   bool float32, bool reopen)
    : virial_(virial), virial_wall_(virial_wall) {
  const auto ng = static_cast<h5::Size>(s.n_grains), nw = static_cast<h5::Size>(s.n_wall);
  const h5::Storage fs = float32 ? h5::Storage::f32 : h5::Storage::f64;
  h5::Id root = out.root();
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

void TrajectoryWriter::frame(const Simulation& sim) {
  const ThreadLimit limit(sim.threads_between_steps());
  const System& s = sim.system();
  auto f = std::make_shared<Frame>();
  f->step = s.step;
  f->time = s.time;
  const Eigen::Index ng = s.n_grains;
  const auto& index = s.input_index;  // (the grains in the input's order)
  f->x = in_input_order(s.x, index, ng);
  f->v = in_input_order(s.v, index, ng);
  if (s.has_spin) f->w = in_input_order(s.w, index, ng);
  f->state = in_input_order(s.state, index);
  if (virial_) f->virial = in_input_order(grain_virial(s, virial_wall_), index, ng);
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

void TrajectoryWriter::drain() {
  if (!pending_.empty()) {
    auto r = take_scattered();
    bg_.submit([this, r] { write(*r); });
  }
  bg_.drain();
}

std::shared_ptr<std::vector<ScatterRecord>> TrajectoryWriter::take_scattered() {
  auto r = std::make_shared<std::vector<ScatterRecord>>();
  r->swap(pending_);
  return r;
}

// (on the background thread)
void TrajectoryWriter::write(const std::vector<ScatterRecord>& recs) {
  h5::quiet();
  for (const auto& rec : recs) {
    sc_id_.append(&rec.id);
    sc_time_.append(&rec.time);
    sc_pos_.append(rec.position.data());
    sc_vel_.append(rec.velocity.data());
  }
}

void TrajectoryWriter::write(const Frame& f) {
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

}  // namespace gj::dem
