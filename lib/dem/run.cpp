#include "dem/run.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>
#include <stdexcept>
#include <unordered_map>

#include "cli/cli.hpp"
#include "core/error.hpp"
#include "dem/progress.hpp"
#include "dem/simulation.hpp"
#include "io/atomic.hpp"
#include "io/background.hpp"
#include "scene/jet.hpp"
#include "scene/wall.hpp"

namespace gj::dem {

namespace {

std::atomic<int> g_signal{0};
extern "C" void on_signal(int sig) { g_signal.store(sig); }

// SIGINT/SIGTERM set a flag that the step loop checks; the previous handlers come back after.
struct SignalGuard {
  using Handler = void (*)(int);
  Handler old_int, old_term;
  SignalGuard() {
    g_signal.store(0);
    old_int = std::signal(SIGINT, on_signal);
    old_term = std::signal(SIGTERM, on_signal);
  }
  ~SignalGuard() {
    std::signal(SIGINT, old_int);
    std::signal(SIGTERM, old_term);
  }
};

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

// --- checkpoints -------------------------------------------------------------------------------
// A checkpoint is a copy of the trajectory so far plus /checkpoint: the complete state (positions,
// velocities, spins, the integrator's previous-step arrays, flags, the contact springs).

void write_matrix(hid_t g, const std::string& name, const Eigen::Matrix3Xd& m) {
  h5::write_dataset(g, name, m.data(), {static_cast<hsize_t>(m.cols()), 3});
}

// Finite values, and positions and velocities within 1e6 (d, u0): far beyond any scene, and far
// from the magnitudes where the cell list's integer cell coordinates overflow (a NaN or 1e308
// there is undefined behaviour, not an error message).
void check_state(const Eigen::Matrix3Xd& m, const std::string& what, double limit = scene::kPositionBound) {
  for (Eigen::Index i = 0; i < m.cols(); ++i)
    if (!m.col(i).allFinite() || m.col(i).cwiseAbs().maxCoeff() > limit)
      fail("{}: particle {} has a non-finite value or one beyond {:g} ({} {} {})", what, i, limit, m(0, i), m(1, i), m(2, i));
}

// Refuses a scene whose grains start overlapping one another, or a wall particle, by more than
// `limit` (the run's overlap guard; two grains at one place overlap by d and have no contact
// normal at all). A hashed grid of d-wide cells: each pair closer than d shares or neighbours a cell.
void check_start_overlaps(const Eigen::Matrix3Xd& grains, const Eigen::Matrix3Xd& wall, double limit,
                          const std::string& jet, const std::string& wall_file) {
  const Eigen::Index ng = grains.cols(), n = ng + wall.cols();
  auto at = [&](Eigen::Index i) -> Eigen::Vector3d { return i < ng ? grains.col(i) : wall.col(i - ng); };
  constexpr std::int64_t kOffset = std::int64_t{1} << 20, kBits = 21;  // |x| <= 1e6 (check_state)
  auto key = [&](std::int64_t cx, std::int64_t cy, std::int64_t cz) {
    return ((cx + kOffset) << (2 * kBits)) | ((cy + kOffset) << kBits) | (cz + kOffset);
  };
  auto cell = [&](const Eigen::Vector3d& x, int k) { return static_cast<std::int64_t>(std::floor(x[k])); };
  std::unordered_map<std::int64_t, Eigen::Index> head;
  std::vector<Eigen::Index> next(static_cast<std::size_t>(n), -1);
  head.reserve(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d x = at(i);
    auto [it, fresh] = head.try_emplace(key(cell(x, 0), cell(x, 1), cell(x, 2)), i);
    if (!fresh) {
      next[static_cast<std::size_t>(i)] = it->second;
      it->second = i;
    }
  }
  for (Eigen::Index i = 0; i < ng; ++i) {
    const Eigen::Vector3d x = at(i);
    const std::int64_t c[3] = {cell(x, 0), cell(x, 1), cell(x, 2)};
    for (int dx = -1; dx <= 1; ++dx)
      for (int dy = -1; dy <= 1; ++dy)
        for (int dz = -1; dz <= 1; ++dz) {
          const auto it = head.find(key(c[0] + dx, c[1] + dy, c[2] + dz));
          if (it == head.end()) continue;
          for (Eigen::Index j = it->second; j >= 0; j = next[static_cast<std::size_t>(j)]) {
            if (j < ng && j <= i) continue;  // each grain pair once
            const double overlap = kDiameter - (at(j) - x).norm();
            if (overlap <= limit) continue;
            if (j < ng)
              fail("{}: grains {} and {} overlap by {:.4g} d{}, above the overlap limit {:g} d", jet, i, j, overlap,
                   overlap >= kDiameter ? " (at the same position)" : "", limit);
            fail("{}: grain {} overlaps wall particle {} of {} by {:.4g} d, above the overlap limit {:g} d", jet, i,
                 j - ng, wall_file, overlap, limit);
          }
        }
  }
}

Eigen::Matrix3Xd read_matrix(const io::InputFile& in, const std::string& name, Eigen::Index n) {
  h5::Dims dims;
  const auto v = h5::read_dataset<double>(in.root(), "checkpoint/" + name, &dims);
  if (dims.size() != 2 || dims[1] != 3 || static_cast<Eigen::Index>(dims[0]) != n)
    fail("{}: /checkpoint/{} must be [{}][3]", in.path(), name, n);
  Eigen::Matrix3Xd m = Eigen::Map<const Eigen::Matrix3Xd>(v.data(), 3, n);
  const bool bounded = name == "x" || name == "v" || name == "v_prev";
  check_state(m, fmt::format("{}: /checkpoint/{}", in.path(), name), bounded ? scene::kPositionBound : HUGE_VAL);
  return m;
}

void write_checkpoint(const std::string& path, const io::OutputFile& traj, const Simulation& sim,
                      const io::Provenance& prov) {
  io::OutputFile ck(path, prov);
  for (const char* g : {"particles", "observables", "scattered", "connectivity"})
    if (h5::exists(traj.root(), g)) h5::copy(traj.root(), g, ck.root(), g);
  h5::Handle dst = h5::require_group(ck.root(), "parameters");
  h5::Handle src = h5::open_group(traj.root(), "parameters");
  for (const char* tool : {"jetgen", "wallgen", "demrun"})
    if (h5::exists(src, tool)) h5::copy(src, tool, dst, tool);
  const System& s = sim.system();
  h5::Handle g = h5::create_group(ck.root(), "checkpoint");
  write_matrix(g, "x", s.x);
  write_matrix(g, "v", s.v);
  write_matrix(g, "a", s.a);
  write_matrix(g, "a_prev", s.a_prev);
  write_matrix(g, "v_prev", s.v_prev);
  if (s.has_spin) {
    write_matrix(g, "w", s.w);
    write_matrix(g, "alpha", s.alpha);
    write_matrix(g, "alpha_prev", s.alpha_prev);
  }
  std::vector<std::int8_t> active(s.active.begin(), s.active.end());
  h5::write_dataset(g, "active", active.data(), {active.size()}, {h5::Storage::i8, true});
  const auto wake = sim.wake_state();
  std::vector<std::int8_t> dormant(wake.dormant.begin(), wake.dormant.end());
  h5::write_dataset(g, "dormant", dormant.data(), {dormant.size()}, {h5::Storage::i8, true});
  std::vector<std::array<std::int32_t, 2>> pairs;
  std::vector<double> springs;
  sim.contact_history(pairs, springs);
  std::vector<std::int64_t> flat;
  for (const auto& [i, j] : pairs) flat.insert(flat.end(), {i, j});
  h5::write_dataset(g, "pairs", flat.data(), {pairs.size(), 2}, {h5::Storage::i64, true});
  h5::write_dataset(g, "springs", springs.data(), {pairs.size(), 3});
  Parameters p;
  p.set("step", static_cast<std::int64_t>(s.step));
  p.set("time", s.time);
  p.set("has_history", static_cast<std::int64_t>(s.has_history));
  p.set("n_grains", static_cast<std::int64_t>(s.n_grains));
  p.set("n_wall", static_cast<std::int64_t>(s.n_wall));
  p.set("wake_h_cut", wake.h_cut);
  p.set("wake_t_cut", wake.t_cut);
  h5::write_attrs(g, p);
  ck.commit();
}

constexpr double kMaxSteps = 1e10;  // weeks of the standard scene on one core
constexpr double kLongSteps = 1e8;  // hours of the standard scene on one core

// HDF5 1.10 can crash inside H5Ocopy when a write fails (a full disk: a double free, then
// segfaults), so the checkpoint is written by a child process, a copy of this one: such a crash
// costs that checkpoint, never the run. Throws InputError when no checkpoint was written.
void write_checkpoint_apart(const std::string& path, const io::OutputFile& traj, const Simulation& sim,
                            const io::Provenance& prov) {
  // The trajectory's pending writes go out here, in this process: the child only reads the file
  // (space it allocated would be unknown to this process's HDF5).
  h5::flush(traj.root());
  int pipe_fds[2];
  if (::pipe(pipe_fds) != 0) fail("{}: cannot write the checkpoint: {}", path, std::strerror(errno));
  std::fflush(nullptr);
  const pid_t pid = ::fork();
  if (pid < 0) {
    const int err = errno;
    ::close(pipe_fds[0]);
    ::close(pipe_fds[1]);
    fail("{}: cannot start the checkpoint writer: {}", path, std::strerror(err));
  }
  if (pid == 0) {  // the child: write, report, and leave without running exit handlers
    ::close(pipe_fds[0]);
    if (const int null = ::open("/dev/null", O_WRONLY); null >= 0) ::dup2(null, STDERR_FILENO);  // glibc's abort text
    std::string why;
    try {
      write_checkpoint(path, traj, sim, prov);
      ::_exit(0);
    } catch (const std::exception& e) {
      why = e.what();
    } catch (...) {
      why = "unknown error";
    }
    for (std::size_t done = 0; done < why.size();) {
      const ssize_t k = ::write(pipe_fds[1], why.data() + done, why.size() - done);
      if (k <= 0) break;
      done += static_cast<std::size_t>(k);
    }
    ::_exit(1);
  }
  ::close(pipe_fds[1]);
  std::string why;
  char buf[512];
  for (ssize_t k; (k = ::read(pipe_fds[0], buf, sizeof buf)) != 0;) {
    if (k < 0 && errno == EINTR) continue;
    if (k < 0) break;
    why.append(buf, static_cast<std::size_t>(k));
  }
  ::close(pipe_fds[0]);
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return;
  std::remove(io::temporary_name(path, pid).c_str());  // left by a writer that crashed
  if (!why.empty()) throw InputError(why);
  // A crash inside HDF5 says nothing; the folder's free space against the trajectory's size (the
  // checkpoint holds a copy of it) usually tells why.
  namespace fs = std::filesystem;
  const fs::path dir = io::folder_of(path);
  std::error_code ec, ec_size;
  const auto space = fs::space(dir, ec);
  const auto needed = fs::file_size(traj.temp_path(), ec_size);
  const std::string how =
      WIFSIGNALED(status) ? fmt::format("signal {}", WTERMSIG(status)) : fmt::format("exit {}", WEXITSTATUS(status));
  if (!ec && !ec_size && space.available < needed)
    fail("{}: No space left on device (the checkpoint writer ended by {}: {} KiB free in '{}', about {} KiB needed)",
         path, how, space.available / 1024, dir.string(), needed / 1024);
  fail("{}: the checkpoint writer ended by {}", path, how);
}

struct Setup {
  DemParams::Resolved params{};
  Zone zone;
  double t_end = 250, frame_dt = 1, overlap_limit = 0.2;
  std::int64_t frame_every = 1;
  bool virial = false, virial_wall = true, float32 = false;
};

DemParams::Resolved resolved_from(const Parameters& p, const std::string& where) {
  DemParams::Resolved r{};
  r.kn = p.real("kn", where);
  r.eta_n = p.real("eta_n", where);
  r.kt = p.real("kt", where);
  r.eta_t = p.real("eta_t", where);
  r.mu = p.real("mu", where);
  r.kp = p.real("kp", where);
  r.eta_p = p.real("eta_p", where);
  r.dt = p.real("dt", where);
  r.dt_max = p.real("dt_max", where);
  if (const auto* rule = p.find("dt_rule"); rule && std::holds_alternative<std::string>(*rule))
    r.dt_rule = std::get<std::string>(*rule);
  r.e = p.real("e", where);
  r.t_c = p.real("t_c", where);
  r.clip = p.integer("clip", where) != 0;
  r.integrator = parse_integrator(p.text("integrator", where));
  const auto* g = p.find("gravity");
  if (!g || !std::holds_alternative<std::vector<double>>(*g) || std::get<std::vector<double>>(*g).size() != 3)
    fail("{}: parameter 'gravity' must be 3 numbers", where);
  const auto& gv = std::get<std::vector<double>>(*g);
  r.gravity = Eigen::Vector3d(gv[0], gv[1], gv[2]);
  r.skin = p.real("skin", where);
  // Checkpoints from before the dormant crystal computed every grain.
  r.wake_tol = p.has("wake_tol") ? p.real("wake_tol", where) : 0.0;
  r.wake_margin = p.has("wake_margin") ? p.real("wake_margin", where) : 4.0;
  // Records from before the law options: Hooke, Cundall-Strack friction exactly when mu > 0.
  r.normal = p.has("normal") ? p.text("normal", where) : "hooke";
  r.tangential = p.has("tangential") ? p.text("tangential", where) : (r.mu > 0 ? "cundall-strack" : "none");
  r.linear = !p.has("dt_overlap");
  if (p.has("contact_speed")) r.contact_speed = p.real("contact_speed", where);
  if (p.has("dt_overlap")) r.dt_overlap = p.real("dt_overlap", where);
  return r;
}

Parameters setup_parameters(const Setup& s) {
  Parameters p = as_parameters(s.params);
  p.set("t_end", s.t_end);
  p.set("frame_dt", s.frame_dt);
  p.set("frame_every", s.frame_every);
  p.set("zone_radius", s.zone.radius);
  p.set("z_min", s.zone.z_min);
  p.set("virial", static_cast<std::int64_t>(s.virial));
  if (!s.virial_wall) p.set("virial_wall", std::int64_t{0});  // (absent: 1, as before the option)
  p.set("float32", static_cast<std::int64_t>(s.float32));
  p.set("overlap_limit", s.overlap_limit);
  return p;
}

void check_finite_positive(double v, const char* opt, bool allow_zero = false) {
  if (!std::isfinite(v) || v < 0 || (!allow_zero && v == 0))
    fail("{} {:g} is out of range: must be {}", opt, v, allow_zero ? ">= 0" : "> 0");
}

}  // namespace

void run_demrun(const RunOptions& opt, const io::Provenance& prov) {
  namespace fs = std::filesystem;
  const bool resuming = !opt.resume.empty();
  if (!resuming && opt.jet.empty()) throw UsageError("give the jet: --jet FILE (or --resume CHECKPOINT)");
  if (opt.checkpoint_dt && opt.checkpoint.empty()) throw UsageError("--checkpoint-dt needs --checkpoint FILE");
  if (opt.checkpoint_dt) check_finite_positive(*opt.checkpoint_dt, "--checkpoint-dt");
  if (opt.t_end) check_finite_positive(*opt.t_end, "--t-end");
  const Progress::Mode pmode = Progress::parse(opt.progress);
  cli::set_threads(opt.threads);
  // More threads than cores: a thread waiting for another's part of a step spins on its core
  // before it yields (Engine::await), holding it from the thread it waits for, so such a run is
  // slower, not faster (docs/PERFORMANCE.md, "The thread split").
  if (const int cores = cli::cores(); opt.threads > cores)
    std::fprintf(stderr,
                 "%s: note: --threads %d is more than the %d cores here; the threads wait for each other "
                 "(spinning before they yield), so this run will be slower than with --threads %d\n",
                 prov.tool.c_str(), opt.threads, cores, cores);

  Setup set;
  std::optional<io::InputFile> ck_in, jet_in, wall_in;
  Parameters ck_state;  // /checkpoint's attributes, read once when resuming
  ParticleSet grains;
  std::optional<WallInput> wall;

  if (resuming) {
    ck_in.emplace(opt.resume);
    if (!ck_in->has("checkpoint")) fail("{}: not a demrun checkpoint (no /checkpoint group)", opt.resume);
    const Parameters p = ck_in->parameters("demrun");
    const std::string where = opt.resume + ": /parameters/demrun";
    set.params = resolved_from(p, where);
    set.t_end = opt.t_end.value_or(p.real("t_end", where));
    set.frame_dt = p.real("frame_dt", where);
    set.frame_every = p.integer("frame_every", where);
    set.zone = {p.real("zone_radius", where), p.real("z_min", where)};
    set.virial = p.integer("virial", where) != 0;
    set.virial_wall = !p.has("virial_wall") || p.integer("virial_wall", where) != 0;
    set.float32 = p.integer("float32", where) != 0;
    set.overlap_limit = p.real("overlap_limit", where);
    // The stored values are checked as a fresh run's would be: a damaged checkpoint must not
    // divide by zero (frame_every), step for ever (dt) or step beyond the stability bound.
    {
      const auto& r = set.params;
      for (const double v : {r.kn, r.eta_n, r.kt, r.eta_t, r.mu, r.kp, r.eta_p, r.dt, r.skin, set.frame_dt,
                             set.overlap_limit, r.gravity[0], r.gravity[1], r.gravity[2]})
        if (!std::isfinite(v)) fail("{}: a non-finite value", where);
      if (!(r.kn > 0 && r.eta_n >= 0 && r.kt >= 0 && r.eta_t >= 0 && r.mu >= 0 && r.kp >= 0 && r.eta_p >= 0 &&
            r.skin > 0 && set.overlap_limit > 0 && (r.tangential == "none" || r.kt > 0) &&
            std::isfinite(r.dt_overlap) && r.dt_overlap > 0 && r.dt_overlap <= 0.5))
        fail("{}: a contact parameter out of range", where);
      // The bound as the law gives it (an unknown law: InputError naming the record).
      std::unique_ptr<ContactModel> law;
      try {
        law = contact_model(r);
      } catch (const UsageError& e) {
        fail("{}: {}", where, e.what());
      }
      if (law->linear() != r.linear) fail("{}: dt_overlap does not match the law {}", where, r.normal);
      const double bound = stability_bound(r, ck_in->has("particles/wall"));
      if (!(r.dt > 0 && r.dt <= bound))
        fail("{}: dt {:g} is not in (0, the stability bound]", where, r.dt);
      if (set.frame_every < 1) fail("{}: frame_every {} must be >= 1", where, set.frame_every);
      if (!(set.t_end > 0 && set.t_end / r.dt < 1e15)) fail("{}: t_end {:g} is out of range", where, set.t_end);
    }
    ck_state = h5::read_attrs(h5::open_group(ck_in->root(), "checkpoint"));
    const Parameters& c = ck_state;
    const auto ng = static_cast<Eigen::Index>(c.integer("n_grains", opt.resume));
    if (ng < 1 || c.integer("n_wall", opt.resume) < 0)
      fail("{}: /checkpoint n_grains {} and n_wall {} out of range", opt.resume, ng, c.integer("n_wall", opt.resume));
    grains.position = read_matrix(*ck_in, "x", ng + c.integer("n_wall", opt.resume)).leftCols(ng);
    grains.velocity.setZero(3, ng);
    if (ck_in->has("particles/wall")) {
      const auto topo = scene::read_wall_topology(*ck_in);
      wall = WallInput{topo.particles.position, Eigen::Matrix3Xd::Zero(3, topo.particles.size()),
                       topo.particles.position, topo.links, topo.rest_length};
    }
  } else {
    jet_in.emplace(opt.jet);
    // A trajectory holds grains that already left the run (scattered): started again, they
    // would fly once more. A run goes on from its checkpoint instead.
    if (jet_in->maybe_parameters("demrun"))
      fail("{}: is a demrun trajectory, not a jet (continue a run with --resume CHECKPOINT)", opt.jet);
    grains = jet_in->particles("grains");
    if (!std::isfinite(opt.overlap_limit) || opt.overlap_limit <= 0 || opt.overlap_limit > 0.5)
      fail("--overlap-limit {:g} is out of range: must be in (0, 0.5] d", opt.overlap_limit);
    // (the guard's limit: the largest overlap, where a Hertzian contact is at its stiffest)
    set.params = opt.params.resolve(!opt.wall.empty(), opt.overlap_limit);
    set.t_end = opt.t_end.value_or(250.0);
    set.frame_dt = opt.frame_dt;
    check_finite_positive(set.frame_dt, "--frame-dt");
    set.frame_every = std::max<std::int64_t>(1, std::llround(set.frame_dt / set.params.dt));
    if (set.frame_dt < set.params.dt * 0.999)
      fail("--frame-dt {:g} is shorter than the time step {:g}", set.frame_dt, set.params.dt);
    check_finite_positive(opt.margin_r, "--margin-r", true);
    check_finite_positive(opt.margin_z, "--margin-z", true);
    set.overlap_limit = opt.overlap_limit;
    set.virial = opt.virial;
    set.virial_wall = opt.virial_wall;
    set.float32 = opt.float32;
    if (!opt.wall.empty()) {
      wall_in.emplace(opt.wall);
      const auto topo = scene::read_wall_topology(*wall_in);
      double r_tar = 0;
      for (Eigen::Index q = 0; q < topo.particles.size(); ++q)
        r_tar = std::max(r_tar, topo.particles.position.col(q).head<2>().norm());
      if (const auto* r = topo.params.find("radius")) r_tar = std::get<double>(*r);
      set.zone = {r_tar + opt.margin_r, -opt.margin_z};
      wall = WallInput{topo.particles.position, topo.particles.velocity, topo.particles.position,
                       topo.links, topo.rest_length};
    }
    if (opt.zone_radius) {
      check_finite_positive(*opt.zone_radius, "--zone-radius");
      set.zone.radius = *opt.zone_radius;
    }
    if (!wall && !opt.zone_radius) set.zone = Zone{};  // no target: grains fly until --t-end
    if (set.params.tangential == "none" && grains.angular_velocity) grains.angular_velocity.reset();
  }

  if (!resuming) {
    check_state(grains.position, opt.jet + ": /particles/grains/position");
    check_state(grains.velocity, opt.jet + ": /particles/grains/velocity");
    if (grains.angular_velocity)
      check_state(*grains.angular_velocity, opt.jet + ": /particles/grains/angular_velocity", HUGE_VAL);
    if (wall) {
      check_state(wall->position, opt.wall + ": /particles/wall/anchor");
      check_state(wall->velocity, opt.wall + ": /particles/wall/velocity");
    }
    check_start_overlaps(grains.position, wall ? wall->position : Eigen::Matrix3Xd(3, 0), set.overlap_limit,
                         opt.jet, opt.wall);
  }
  // A step count no machine gets through (a --dt typed in the wrong unit) is refused; a very
  // long run is said so before it starts.
  if (const double steps = set.t_end / set.params.dt; steps > kMaxSteps)
    fail("t_end {:g} / dt {:g} is {:.3g} steps, more than {:.0e} (the default dt is 0.02 t_c = {:.3g})", set.t_end,
         set.params.dt, steps, kMaxSteps, 0.02 * set.params.t_c);
  else if (steps > kLongSteps)
    std::fprintf(stderr, "%s: note: %.3g steps of dt = %.3g (the default dt is 0.02 t_c = %.3g)\n", prov.tool.c_str(),
                 steps, set.params.dt, 0.02 * set.params.t_c);
  Simulation sim(set.params, grains, wall, set.zone, set.overlap_limit);
  io::OutputFile out(opt.output, prov);
  std::unique_ptr<TrajectoryWriter> writer;
  if (resuming) {
    for (const char* g : {"particles", "observables", "scattered", "connectivity"})
      if (ck_in->has(g)) h5::copy(ck_in->root(), g, out.root(), g);
    out.copy_parameters_from(*ck_in);
    // Restore the state exactly as checkpointed.
    System& s = sim.system();
    const Parameters& c = ck_state;
    const Eigen::Index n = s.size();
    s.x = read_matrix(*ck_in, "x", n);
    s.v = read_matrix(*ck_in, "v", n);
    s.a = read_matrix(*ck_in, "a", n);
    s.a_prev = read_matrix(*ck_in, "a_prev", n);
    s.v_prev = read_matrix(*ck_in, "v_prev", n);
    if (s.has_spin) {
      s.w = read_matrix(*ck_in, "w", n);
      s.alpha = read_matrix(*ck_in, "alpha", n);
      s.alpha_prev = read_matrix(*ck_in, "alpha_prev", n);
    }
    const auto active = h5::read_dataset<std::int8_t>(ck_in->root(), "checkpoint/active");
    if (static_cast<Eigen::Index>(active.size()) != n) fail("{}: /checkpoint/active has the wrong size", opt.resume);
    s.active.assign(active.begin(), active.end());
    for (Eigen::Index i = 0; i < s.n_grains; ++i) s.state[i] = s.active[i] ? 0 : 1;
    s.step = c.integer("step", opt.resume);
    s.time = c.real("time", opt.resume);
    s.has_history = c.integer("has_history", opt.resume) != 0;
    h5::Dims dims, sdims;
    const auto flat = h5::read_dataset<std::int64_t>(ck_in->root(), "checkpoint/pairs", &dims);
    const auto springs = h5::read_dataset<double>(ck_in->root(), "checkpoint/springs", &sdims);
    if (dims.size() != 2 || dims[1] != 2 || sdims.size() != 2 || sdims[0] != dims[0] || sdims[1] != 3)
      fail("{}: /checkpoint/pairs must be [P][2] and /checkpoint/springs [P][3]", opt.resume);
    if (!s.has_spin && dims[0] != 0) fail("{}: /checkpoint/pairs: springs in a frictionless run", opt.resume);
    std::vector<std::array<std::int32_t, 2>> pairs;
    for (std::size_t m = 0; m + 1 < flat.size(); m += 2) {
      // restore() needs grain-first pairs (i < j) in ascending order, inside the system.
      const std::int64_t i = flat[m], j = flat[m + 1];
      const bool ordered = pairs.empty() || i > pairs.back()[0] || (i == pairs.back()[0] && j > pairs.back()[1]);
      if (i < 0 || i >= s.n_grains || j <= i || j >= n || !ordered)
        fail("{}: /checkpoint/pairs row {} ({}, {}) is not a pair of this system in order", opt.resume, m / 2, i, j);
      pairs.push_back({static_cast<std::int32_t>(i), static_cast<std::int32_t>(j)});
    }
    for (const double x : springs)
      if (!std::isfinite(x)) fail("{}: /checkpoint/springs: a non-finite value", opt.resume);
    // The dormant crystal (absent from checkpoints made before it: nothing dormant).
    Simulation::WakeState wake;
    wake.dormant.assign(s.n_grains, 0);
    if (ck_in->has("checkpoint/dormant")) {
      const auto d = h5::read_dataset<std::int8_t>(ck_in->root(), "checkpoint/dormant");
      if (static_cast<Eigen::Index>(d.size()) != s.n_grains) fail("{}: /checkpoint/dormant has the wrong size", opt.resume);
      for (Eigen::Index i = 0; i < s.n_grains; ++i) wake.dormant[i] = d[i] != 0 && s.active[i];
      wake.h_cut = c.real("wake_h_cut", opt.resume);
      wake.t_cut = c.real("wake_t_cut", opt.resume);
      // h_cut is -inf when nothing disturbs the crystal (no target): only NaN is damage.
      if (std::isnan(wake.h_cut) || !std::isfinite(wake.t_cut))
        fail("{}: /checkpoint: wake_h_cut or wake_t_cut is not a number", opt.resume);
    }
    try {
      sim.restore_wake(wake);  // after the velocities: the crystal's comes from its grains
    } catch (const std::invalid_argument& e) {
      fail("{}: /checkpoint/dormant: {}", opt.resume, e.what());
    }
    sim.restore(pairs, springs);
    Parameters p = setup_parameters(set);
    p.set("resumed_from", opt.resume);
    p.set("resumed_at_step", static_cast<std::int64_t>(s.step));
    out.write_parameters(p);
    writer = std::make_unique<TrajectoryWriter>(out, s, set.virial, set.virial_wall, set.float32, true);
  } else {
    out.copy_parameters_from(*jet_in);
    if (wall_in) {
      out.copy_parameters_from(*wall_in);
    }
    out.write_parameters(setup_parameters(set));
    writer = std::make_unique<TrajectoryWriter>(out, sim.system(), set.virial, set.virial_wall, set.float32, false);
    if (wall_in) {
      // Once the writer has made /particles/wall, which the links' particles_group names.
      scene::write_wall_links(out, wall->links, wall->rest);
      const auto& anchor = sim.system().wall.anchor;
      h5::write_dataset(out.root(), "particles/wall/anchor", anchor.data(), {static_cast<hsize_t>(anchor.cols()), 3});
    }
    writer->frame(sim);
  }

  const double dt = set.params.dt;
  const auto total_steps = static_cast<std::int64_t>(std::ceil(set.t_end / dt - 0.5));
  // A checkpoint that cannot be written (a full disk, a folder gone) must not cost the run: it
  // goes on, its trajectory is kept, and the run fails at the end naming the checkpoint.
  std::string ck_error;
  bool ck_current = true;  // the checkpoint on disk holds the last state written
  std::optional<double> ck_time;  // of the last checkpoint written
  auto checkpoint = [&] {
    try {
      write_checkpoint_apart(opt.checkpoint, out, sim, prov);
      ck_current = true;
      ck_time = sim.time();
    } catch (const std::exception& e) {
      if (ck_error.empty())
        std::fprintf(stderr, "%s: warning: %s; the run goes on (the trajectory is kept)\n", prov.tool.c_str(),
                     e.what());
      ck_error = e.what();
      ck_current = false;
    }
  };
  const std::int64_t ck_every = opt.checkpoint_dt ? std::max<std::int64_t>(1, std::llround(*opt.checkpoint_dt / dt)) : 0;
  Progress progress(pmode, prov.tool, total_steps, sim.steps());
  SignalGuard signals;
  std::string stop;
  double awake_steps = 0;  // grains in flight and awake, summed over the steps (Progress sums all)
  try {
    // (the clock from steps() and time(): system() would bring the dormant grains up to date)
    while (sim.steps() < total_steps && sim.in_flight() > 0) {
      sim.step();
      const std::int64_t step = sim.steps();
      writer->scattered(sim.take_scattered());
      if (step % set.frame_every == 0) writer->frame(sim);
      if (ck_every && step % ck_every == 0) {
        writer->drain();
        checkpoint();
      }
      progress.update(step, sim.time(), sim.in_flight(), sim.in_flight());
      awake_steps += static_cast<double>(sim.in_flight() - sim.dormant_count());
      if (const int sig = g_signal.load()) {
        stop = fmt::format("interrupted by {} at step {} (t = {:.6g})", sig == SIGINT ? "SIGINT" : "SIGTERM", step, sim.time());
        break;
      }
    }
  } catch (const GuardError& e) {
    stop = e.what();
  }
  const System& s = sim.system();
  const bool finished = stop.empty();
  const bool guard = !finished && g_signal.load() == 0;
  // The checkpoint holds the frames on the frame grid only, so that a resumed run writes the
  // same frames as one that never stopped; the output also gets the final state as a frame.
  writer->drain();
  if (!opt.checkpoint.empty() && !guard) checkpoint();
  if (s.step % set.frame_every != 0) writer->frame(sim);
  writer->drain();
  h5::write_attr(out.root(), "finished", static_cast<std::int64_t>(finished));
  h5::write_attr(out.root(), "stop_reason", finished ? std::string(sim.in_flight() ? "t_end" : "no grain in flight") : stop);
  if (!ck_error.empty()) h5::write_attr(out.root(), "checkpoint_error", ck_error);
  writer.reset();
  out.commit();
  progress.finish(s.step, s.time, sim.in_flight(), finished ? "done" : "stopped");
  if (pmode != Progress::Mode::none) {
    std::string how = fmt::format("{} pair-list builds", sim.list_builds());
    if (sim.unshared_steps() > 0)
      how += fmt::format("; {} of the steps on one thread (under {} listed pairs per thread)", sim.unshared_steps(),
                         Simulation::kMinPairsPerThread);
    if (set.params.wake_tol > 0 && progress.grain_steps() > 0)
      how = fmt::format("dormant crystal (--wake-tol {:g}): {:.1f}% of the grain-steps in flight computed, {} wakes "
                        "(largest overlap of a woken grain {:.2g} d; the crystal moved back {:.2g} d in all to undo such overlaps); {}",
                        set.params.wake_tol, 100 * awake_steps / progress.grain_steps(), sim.wakes(),
                        sim.max_wake_overlap(), sim.wake_shift(), how);
    std::fprintf(stderr, "%s: %s\n", prov.tool.c_str(), how.c_str());
  }
  const std::string ck_failed =
      ck_error.empty() ? std::string()
      : ck_current     ? fmt::format("a checkpoint failed ({}), a later one succeeded", ck_error)
      : ck_time        ? fmt::format("the checkpoint failed ({}); {} holds the state at t = {:.6g}", ck_error,
                                     opt.checkpoint, *ck_time)
                       : fmt::format("the checkpoint failed ({}); none was written", ck_error);
  if (!finished) {
    std::string where = fmt::format("frames so far in {}", opt.output);
    if (!ck_failed.empty())
      where += "; " + ck_failed;
    else if (!opt.checkpoint.empty())
      where += guard ? fmt::format(", last checkpoint in {}", opt.checkpoint)
                     : fmt::format(", checkpoint in {} (continue with --resume {})", opt.checkpoint, opt.checkpoint);
    fail("{}; {}", stop, where);
  }
  if (!ck_failed.empty()) fail("the run finished and {} is complete, but {}", opt.output, ck_failed);
}

}  // namespace gj::dem
