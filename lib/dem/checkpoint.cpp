#include "dem/checkpoint.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <stdexcept>

#include "core/error.hpp"
#include "core/threads.hpp"
#include "io/atomic.hpp"

namespace gj::dem {

namespace {

// All columns of m (grains, then wall particles), the grains in the input's order.
void write_matrix(h5::Id g, const std::string& name, const Eigen::Matrix3Xd& m, const std::vector<std::int32_t>& index) {
  const Eigen::Matrix3Xd out = in_input_order(m, index, m.cols());
  h5::write_dataset(g, name, out.data(), {static_cast<h5::Size>(out.cols()), 3});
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
  // Everything per grain in the input's order (the run may have renumbered its grains).
  const auto& index = s.input_index;
  h5::Handle g = h5::create_group(ck.root(), "checkpoint");
  write_matrix(g, "x", s.x, index);
  write_matrix(g, "v", s.v, index);
  write_matrix(g, "a", s.a, index);
  write_matrix(g, "a_prev", s.a_prev, index);
  write_matrix(g, "v_prev", s.v_prev, index);
  if (s.has_spin) {
    write_matrix(g, "w", s.w, index);
    write_matrix(g, "alpha", s.alpha, index);
    write_matrix(g, "alpha_prev", s.alpha_prev, index);
  }
  const auto active_in = in_input_order(s.active, index);
  std::vector<std::int8_t> active(active_in.begin(), active_in.end());
  h5::write_dataset(g, "active", active.data(), {active.size()}, {h5::Storage::i8, true});
  const auto wake = sim.wake_state();
  const auto dormant_in = in_input_order(wake.dormant, index);
  std::vector<std::int8_t> dormant(dormant_in.begin(), dormant_in.end());
  h5::write_dataset(g, "dormant", dormant.data(), {dormant.size()}, {h5::Storage::i8, true});
  std::vector<std::array<std::int32_t, 2>> pairs;
  std::vector<double> springs;
  sim.contact_history(pairs, springs);
  // The pairs in the input's numbers. They stay in order: every listed grain was in flight at the
  // last build, and a renumbering keeps the order of those (Simulation::renumber; the physics
  // test of renumbering compares them pair by pair).
  const auto ng = static_cast<std::int32_t>(s.n_grains);
  std::vector<std::int64_t> flat;
  for (const auto& [i, j] : pairs)
    flat.insert(flat.end(), {index[static_cast<std::size_t>(i)], j < ng ? index[static_cast<std::size_t>(j)] : j});
  h5::write_dataset(g, "pairs", flat.data(), {pairs.size(), 2}, {h5::Storage::i64, true});
  h5::write_dataset(g, "springs", springs.data(), {pairs.size(), 3});
  Parameters p;
  p.set("step", static_cast<std::int64_t>(s.step));
  p.set("time", s.time);
  p.set("has_history", static_cast<std::int64_t>(s.has_previous_step));  // (the file's name for it)
  p.set("n_grains", static_cast<std::int64_t>(s.n_grains));
  p.set("n_wall", static_cast<std::int64_t>(s.n_wall));
  p.set("wake_h_cut", wake.h_cut);
  p.set("wake_t_cut", wake.t_cut);
  h5::write_attrs(g, p);
  ck.commit();
}

}  // namespace

// Finite values, and positions and velocities within 1e6 (d, u0): far beyond any scene, and far
// from the magnitudes where the cell list's integer cell coordinates overflow (a NaN or 1e308
// there is undefined behaviour, not an error message).
void check_state(const Eigen::Matrix3Xd& m, const std::string& what, double limit) {
  for (Eigen::Index i = 0; i < m.cols(); ++i)
    if (!m.col(i).allFinite() || m.col(i).cwiseAbs().maxCoeff() > limit)
      fail("{}: particle {} has a non-finite value or one beyond {:g} ({} {} {})", what, i, limit, m(0, i), m(1, i), m(2, i));
}

Eigen::Matrix3Xd read_checkpoint_matrix(const io::InputFile& in, const std::string& name, Eigen::Index n) {
  h5::Dims dims;
  const auto v = h5::read_dataset<double>(in.root(), "checkpoint/" + name, &dims);
  if (dims.size() != 2 || dims[1] != 3 || static_cast<Eigen::Index>(dims[0]) != n)
    fail("{}: /checkpoint/{} must be [{}][3]", in.path(), name, n);
  Eigen::Matrix3Xd m = Eigen::Map<const Eigen::Matrix3Xd>(v.data(), 3, n);
  const bool bounded = name == "x" || name == "v" || name == "v_prev";
  check_state(m, fmt::format("{}: /checkpoint/{}", in.path(), name), bounded ? kPositionBound : HUGE_VAL);
  return m;
}

// HDF5 1.10 can crash inside H5Ocopy when a write fails (a full disk: a double free, then
// segfaults), so the checkpoint is written by a child process, a copy of this one: such a crash
// costs that checkpoint, never the run. Throws InputError when no checkpoint was written.
void write_checkpoint_apart(const std::string& path, const io::OutputFile& traj, const Simulation& sim,
                            const io::Provenance& prov) {
  // The trajectory's pending writes go out here, in this process: the child only reads the file
  // (space it allocated would be unknown to this process's HDF5).
  h5::flush(traj.root());
  // A forked child has no OpenMP team (only the forking thread goes on in it), and its first
  // region of several threads would wait for ever for threads that do not exist. So the work
  // that may run on several threads, bringing the dormant crystal up to date, is done here,
  // before the fork, and the child runs its regions on its one thread.
  (void)sim.system();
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
    set_threads(1);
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

System& restore_checkpoint(Simulation& sim, const io::InputFile& ck, const Parameters& c, const std::string& path) {
  // Restore the state exactly as checkpointed.
  System& s = sim.system();
  const Eigen::Index n = s.size();
  s.x = read_checkpoint_matrix(ck, "x", n);
  s.v = read_checkpoint_matrix(ck, "v", n);
  s.a = read_checkpoint_matrix(ck, "a", n);
  s.a_prev = read_checkpoint_matrix(ck, "a_prev", n);
  s.v_prev = read_checkpoint_matrix(ck, "v_prev", n);
  if (s.has_spin) {
    s.w = read_checkpoint_matrix(ck, "w", n);
    s.w.rightCols(s.n_wall).setZero();  // (zero in any checkpoint demrun writes: the wall has no spin)
    s.alpha = read_checkpoint_matrix(ck, "alpha", n);
    s.alpha_prev = read_checkpoint_matrix(ck, "alpha_prev", n);
  }
  const auto active = h5::read_dataset<std::int8_t>(ck.root(), "checkpoint/active");
  if (static_cast<Eigen::Index>(active.size()) != n) fail("{}: /checkpoint/active has the wrong size", path);
  s.active.assign(active.begin(), active.end());
  for (Eigen::Index i = 0; i < s.n_grains; ++i) s.state[i] = s.active[i] ? 0 : 1;
  s.step = c.integer("step", path);
  s.time = c.real("time", path);
  s.has_previous_step = c.integer("has_history", path) != 0;
  h5::Dims dims, sdims;
  const auto flat = h5::read_dataset<std::int64_t>(ck.root(), "checkpoint/pairs", &dims);
  const auto springs = h5::read_dataset<double>(ck.root(), "checkpoint/springs", &sdims);
  if (dims.size() != 2 || dims[1] != 2 || sdims.size() != 2 || sdims[0] != dims[0] || sdims[1] != 3)
    fail("{}: /checkpoint/pairs must be [P][2] and /checkpoint/springs [P][3]", path);
  if (!s.has_spin && dims[0] != 0) fail("{}: /checkpoint/pairs: springs in a frictionless run", path);
  std::vector<std::array<std::int32_t, 2>> pairs;
  for (std::size_t m = 0; m + 1 < flat.size(); m += 2) {
    // restore() needs grain-first pairs (i < j) in ascending order, inside the system.
    const std::int64_t i = flat[m], j = flat[m + 1];
    const bool ordered = pairs.empty() || i > pairs.back()[0] || (i == pairs.back()[0] && j > pairs.back()[1]);
    if (i < 0 || i >= s.n_grains || j <= i || j >= n || !ordered)
      fail("{}: /checkpoint/pairs row {} ({}, {}) is not a pair of this system in order", path, m / 2, i, j);
    pairs.push_back({static_cast<std::int32_t>(i), static_cast<std::int32_t>(j)});
  }
  for (const double x : springs)
    if (!std::isfinite(x)) fail("{}: /checkpoint/springs: a non-finite value", path);
  // The dormant crystal (absent from checkpoints made before it: nothing dormant).
  Simulation::WakeState wake;
  wake.dormant.assign(s.n_grains, 0);
  if (ck.has("checkpoint/dormant")) {
    const auto d = h5::read_dataset<std::int8_t>(ck.root(), "checkpoint/dormant");
    if (static_cast<Eigen::Index>(d.size()) != s.n_grains) fail("{}: /checkpoint/dormant has the wrong size", path);
    for (Eigen::Index i = 0; i < s.n_grains; ++i) wake.dormant[i] = d[i] != 0 && s.active[i];
    wake.h_cut = c.real("wake_h_cut", path);
    wake.t_cut = c.real("wake_t_cut", path);
    // h_cut is -inf when nothing disturbs the crystal (no target): only NaN is damage.
    if (std::isnan(wake.h_cut) || !std::isfinite(wake.t_cut))
      fail("{}: /checkpoint: wake_h_cut or wake_t_cut is not a number", path);
  }
  try {
    sim.restore_wake(wake);  // after the velocities: the crystal's comes from its grains
  } catch (const std::invalid_argument& e) {
    fail("{}: /checkpoint/dormant: {}", path, e.what());
  }
  sim.restore(pairs, springs);
  return s;
}

}  // namespace gj::dem
