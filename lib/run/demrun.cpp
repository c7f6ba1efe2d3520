#include "run/demrun.hpp"

#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <malloc.h>
#include <memory>
#include <unordered_map>

#include "core/error.hpp"
#include "core/threads.hpp"
#include "dem/checkpoint.hpp"
#include "run/progress.hpp"
#include "dem/simulation.hpp"
#include "io/atomic.hpp"
#include "run/trajectory_writer.hpp"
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

constexpr double kMaxSteps = 1e10;  // weeks of the standard scene on one core
constexpr double kLongSteps = 1e8;  // hours of the standard scene on one core

struct Setup {
  DemParams::Resolved params{};
  Zone zone;
  double t_end = 250, frame_dt = 1, overlap_limit = 0.2;
  std::int64_t frame_every = 1;
  bool virial = false, virial_wall = true, float32 = false;
};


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

// The one check of a run's setup, fresh or resumed, before anything is stepped or written: a
// fresh run's options have been refused one by one already (with the option's name); a resumed
// run's come from its checkpoint, which may be damaged and must not divide by zero
// (frame_every), step for ever (dt) or step beyond the stability bound. `where` names the source.
void check_setup(const Setup& set, bool has_wall, const std::string& where) {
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
  const double bound = stability_bound(r, has_wall);
  if (!(r.dt > 0 && r.dt <= bound))
    fail("{}: dt {:g} is not in (0, the stability bound]", where, r.dt);
  if (set.frame_every < 1) fail("{}: frame_every {} must be >= 1", where, set.frame_every);
  if (!(set.t_end > 0 && set.t_end / r.dt < 1e15)) fail("{}: t_end {:g} is out of range", where, set.t_end);
}

// What a run starts from: its setup, the files it reads (open until its output is written)
// and the particles they give.
struct Inputs {
  Setup set;
  struct Files {
    std::optional<io::InputFile> ck_in, jet_in, wall_in;
  } files;
  Parameters ck_state;  // /checkpoint's attributes, read once when resuming
  ParticleSet grains;
  std::optional<Wall> wall;
};

// --resume: the setup and scene recorded in the checkpoint, checked as a fresh run's would be.
void read_resumed(const RunOptions& opt, Inputs& in) {

  Setup& set = in.set;
  std::optional<io::InputFile>& ck_in = in.files.ck_in;
  Parameters& ck_state = in.ck_state;
  ParticleSet& grains = in.grains;
  std::optional<Wall>& wall = in.wall;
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
  ck_state = h5::read_attrs(h5::open_group(ck_in->root(), "checkpoint"));
  const Parameters& c = ck_state;
  const auto ng = static_cast<Eigen::Index>(c.integer("n_grains", opt.resume));
  if (ng < 1 || c.integer("n_wall", opt.resume) < 0)
    fail("{}: /checkpoint n_grains {} and n_wall {} out of range", opt.resume, ng, c.integer("n_wall", opt.resume));
  grains.position = read_checkpoint_matrix(*ck_in, "x", ng + c.integer("n_wall", opt.resume)).leftCols(ng);
  grains.velocity.setZero(3, ng);
  if (ck_in->has("particles/wall")) {
    wall = scene::read_wall_topology(*ck_in);
    wall->velocity.setZero();  // (the checkpoint's state replaces it: restore_checkpoint)
  }
}

// A fresh run: the options, the jet and the wall, checked before any output exists.
void read_fresh(const RunOptions& opt, Inputs& in) {
  Setup& set = in.set;
  std::optional<io::InputFile>& jet_in = in.files.jet_in;
  std::optional<io::InputFile>& wall_in = in.files.wall_in;
  ParticleSet& grains = in.grains;
  std::optional<Wall>& wall = in.wall;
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
    wall = scene::read_wall_topology(*wall_in);
    double r_tar = 0;
    for (Eigen::Index q = 0; q < wall->size(); ++q) r_tar = std::max(r_tar, wall->anchor.col(q).head<2>().norm());
    if (const auto wallgen = wall_in->maybe_parameters("wallgen"))
      if (const auto* r = wallgen->find("radius")) r_tar = std::get<double>(*r);
    set.zone = {r_tar + opt.margin_r, -opt.margin_z};
  }
  if (opt.zone_radius) {
    check_finite_positive(*opt.zone_radius, "--zone-radius");
    set.zone.radius = *opt.zone_radius;
  }
  if (!wall && !opt.zone_radius) set.zone = Zone{};  // no target: grains fly until --t-end
  if (set.params.tangential == "none" && grains.angular_velocity) grains.angular_velocity.reset();

  check_state(grains.position, opt.jet + ": /particles/grains/position");
  check_state(grains.velocity, opt.jet + ": /particles/grains/velocity");
  if (grains.angular_velocity)
    check_state(*grains.angular_velocity, opt.jet + ": /particles/grains/angular_velocity", HUGE_VAL);
  if (wall) {
    check_state(wall->anchor, opt.wall + ": /particles/wall/anchor");
    check_state(wall->velocity, opt.wall + ": /particles/wall/velocity");
  }
  check_start_overlaps(grains.position, wall ? wall->anchor : Eigen::Matrix3Xd(3, 0), set.overlap_limit,
                       opt.jet, opt.wall);
}

// The output's first contents: a resumed run's frames and records so far (copied from its
// checkpoint, whose state it restores into sim), or a fresh run's scene and first frame; then
// the writer that goes on from there.
std::unique_ptr<TrajectoryWriter> start_output(const RunOptions& opt, Inputs& in, Simulation& sim, io::OutputFile& out) {
  const Setup& set = in.set;
  auto& [ck_in, jet_in, wall_in] = in.files;
  if (!opt.resume.empty()) {
    for (const char* g : {"particles", "observables", "scattered", "connectivity"})
      if (ck_in->has(g)) h5::copy(ck_in->root(), g, out.root(), g);
    out.copy_parameters_from(*ck_in);
    // Restore the state exactly as checkpointed.
    System& s = restore_checkpoint(sim, *ck_in, in.ck_state, opt.resume);
    Parameters p = setup_parameters(set);
    p.set("resumed_from", opt.resume);
    p.set("resumed_at_step", static_cast<std::int64_t>(s.step));
    out.write_parameters(p);
    return std::make_unique<TrajectoryWriter>(out, s, set.virial, set.virial_wall, set.float32, true);
  }
  out.copy_parameters_from(*jet_in);
  if (wall_in) out.copy_parameters_from(*wall_in);
  out.write_parameters(setup_parameters(set));
  auto writer = std::make_unique<TrajectoryWriter>(out, sim.system(), set.virial, set.virial_wall, set.float32, false);
  if (wall_in) {
    // Once the writer has made /particles/wall, which the links' particles_group names.
    scene::write_wall_links(out, *in.wall);
    const auto& anchor = sim.system().wall.anchor;
    h5::write_dataset(out.root(), "particles/wall/anchor", anchor.data(), {static_cast<h5::Size>(anchor.cols()), 3});
  }
  writer->frame(sim);
  return writer;
}

// What the steps of this process computed, summed over them: the awake grains in flight (the
// dormant crystal's share) and the listed pairs; the pairs in contact are counted at the list
// builds. clause() gives the means per step (what a step's cost follows, docs/PERFORMANCE.md);
// time_clause() where the loop's time went: Simulation's StepTimes since the loop began
// (times_before) and the loop's own output.
struct Work {
  std::int64_t builds_before, contacts_before;
  StepTimes times_before;
  std::int64_t steps = 0;
  double awake_steps = 0, listed_pairs = 0;
  double output = 0;  // seconds writing frames, scattering records, checkpoints and progress
  void add(const Simulation& sim) {
    ++steps;
    awake_steps += static_cast<double>(sim.in_flight() - sim.dormant_count());
    listed_pairs += static_cast<double>(sim.listed_pairs());
  }
  [[nodiscard]] std::string clause(const Simulation& sim) const {
    const auto builds = sim.list_builds() - builds_before;
    const double per_build = builds > 0 ? static_cast<double>(sim.contacts_at_builds() - contacts_before) / builds : 0;
    return fmt::format("work per step: {:.0f} awake grains, {:.0f} listed pairs, {:.0f} pairs in contact (mean of "
                       "{} builds)", awake_steps / steps, listed_pairs / steps, per_build, builds);
  }
  // Where the stepping loop's `loop` seconds went (StepTimes), in per cent.
  [[nodiscard]] std::string time_clause(const Simulation& sim, double loop) const {
    const StepTimes& t = sim.step_times();
    const StepTimes& b = times_before;
    const double rest = loop - (t.total() - b.total()) - output;
    const auto pc = [&](double seconds) { return loop > 0 ? 100 * seconds / loop : 0.0; };
    return fmt::format("time: forces {:.1f} %, integration {:.1f} %, pair-list builds {:.1f} %, scattering and "
                       "wakes {:.1f} %, output {:.1f} %, the rest {:.1f} % (of {:.3g} s of steps)",
                       pc(t.forces - b.forces), pc(t.integration - b.integration), pc(t.builds - b.builds),
                       pc(t.scattering - b.scattering), pc(output), pc(t.other - b.other + rest), loop);
  }
};

// The closing summary line: list builds, steps on one thread, the dormant crystal's share, the
// work per step and where the stepping loop's time went.
std::string summary(const Simulation& sim, const Setup& set, double grain_steps, const Work& work, double loop) {
  std::string how = fmt::format("{} pair-list builds", sim.list_builds());
  if (sim.unshared_steps() > 0)
    how += fmt::format("; {} of the steps on one thread (under {} listed pairs per thread)", sim.unshared_steps(),
                       Simulation::kMinPairsPerThread);
  if (const auto& tc = sim.team_choice(); tc.steps_alone() > 0)
    how += fmt::format("; {} steps on one thread, which ran them faster than the team (--thread-policy adaptive, "
                       "{} changes)", tc.steps_alone(), tc.changes());
  if (set.params.wake_tol > 0 && grain_steps > 0)
    how = fmt::format("dormant crystal (--wake-tol {:g}): {:.1f}% of the grain-steps in flight computed, {} wakes "
                      "(largest overlap of a woken grain {:.2g} d; the crystal moved back {:.2g} d in all to undo such overlaps); {}",
                      set.params.wake_tol, 100 * work.awake_steps / grain_steps, sim.wakes(), sim.max_wake_overlap(),
                      sim.wake_shift(), how);
  if (work.steps > 0) how += "; " + work.clause(sim) + "; " + work.time_clause(sim, loop);
  return how;
}

// The run's checkpoints. One that cannot be written (a full disk, a folder gone) must not cost
// the run: it goes on, its trajectory is kept, and the run fails at the end naming the
// checkpoint (failure()).
class Checkpoints {
 public:
  Checkpoints(const std::string& path, const io::OutputFile& out, const Simulation& sim, const io::Provenance& prov)
      : path_(path), out_(out), sim_(sim), prov_(prov) {}
  void write() {
    try {
      write_checkpoint_apart(path_, out_, sim_, prov_);
      current_ = true;
      time_ = sim_.time();
    } catch (const std::exception& e) {
      if (error_.empty())
        std::fprintf(stderr, "%s: warning: %s; the run goes on (the trajectory is kept)\n", prov_.tool.c_str(), e.what());
      error_ = e.what();
      current_ = false;
    }
  }
  // The last failure's reason (empty: none failed).
  [[nodiscard]] const std::string& error() const { return error_; }
  // What the failures leave, for the closing error (empty: none failed).
  [[nodiscard]] std::string failure() const {
    if (error_.empty()) return {};
    if (current_) return fmt::format("a checkpoint failed ({}), a later one succeeded", error_);
    if (time_) return fmt::format("the checkpoint failed ({}); {} holds the state at t = {:.6g}", error_, path_, *time_);
    return fmt::format("the checkpoint failed ({}); none was written", error_);
  }

 private:
  const std::string& path_;
  const io::OutputFile& out_;
  const Simulation& sim_;
  const io::Provenance& prov_;
  std::string error_;
  bool current_ = true;        // the checkpoint on disk holds the last state written
  std::optional<double> time_;  // of the last checkpoint written
};

// Every pair-list build makes the list's arrays anew (partners, springs, forces, flags: tens of
// MB each for a million grains). By default glibc maps each such array afresh and the kernel
// zeroes its pages, which took 13 % of a million-grain jet's CPU time (docs/PERFORMANCE.md, "The
// pair list"); kept in the heap instead, the memory one build frees serves the next.
void keep_freed_memory() {
  constexpr int kMax = 1 << 30;  // bytes: an array this large is still mapped on its own
  mallopt(M_MMAP_THRESHOLD, kMax);
  mallopt(M_TRIM_THRESHOLD, kMax);
}

}  // namespace

void run_demrun(const RunOptions& opt, const io::Provenance& prov) {
  keep_freed_memory();
  const bool resuming = !opt.resume.empty();
  if (!resuming && opt.jet.empty()) throw UsageError("give the jet: --jet FILE (or --resume CHECKPOINT)");
  if (opt.checkpoint_dt && opt.checkpoint.empty()) throw UsageError("--checkpoint-dt needs --checkpoint FILE");
  if (opt.checkpoint_dt) check_finite_positive(*opt.checkpoint_dt, "--checkpoint-dt");
  if (opt.t_end) check_finite_positive(*opt.t_end, "--t-end");
  const Progress::Mode pmode = Progress::parse(opt.progress);
  set_threads(opt.threads);
  // More threads than cores: a thread waiting for another's part of a step spins on its core
  // before it yields (dem/range_flags.hpp), holding it from the thread it waits for, so such a run is
  // slower, not faster (docs/PERFORMANCE.md, "The thread split").
  if (const int cores = gj::cores(); opt.threads > cores)
    std::fprintf(stderr,
                 "%s: note: --threads %d is more than the %d cores here; the threads wait for each other "
                 "(spinning before they yield), so this run will be slower than with --threads %d\n",
                 prov.tool.c_str(), opt.threads, cores, cores);

  Inputs in;
  if (resuming)
    read_resumed(opt, in);
  else
    read_fresh(opt, in);
  Setup& set = in.set;
  ParticleSet& grains = in.grains;
  std::optional<Wall>& wall = in.wall;
  check_setup(set, wall.has_value(), resuming ? opt.resume + ": /parameters/demrun" : std::string("the options"));

  // A step count no machine gets through (a --dt typed in the wrong unit) is refused; a very
  // long run is said so before it starts.
  if (const double steps = set.t_end / set.params.dt; steps > kMaxSteps)
    fail("t_end {:g} / dt {:g} is {:.3g} steps, more than {:.0e} (the default dt is 0.02 t_c = {:.3g})", set.t_end,
         set.params.dt, steps, kMaxSteps, 0.02 * set.params.t_c);
  else if (steps > kLongSteps)
    std::fprintf(stderr, "%s: note: %.3g steps of dt = %.3g (the default dt is 0.02 t_c = %.3g)\n", prov.tool.c_str(),
                 steps, set.params.dt, 0.02 * set.params.t_c);
  Simulation sim(set.params, grains, wall, set.zone, set.overlap_limit);
  sim.set_team_choice(TeamChoice(opt.thread_policy == "adaptive"));
  sim.set_renumbering(Simulation::kRenumberEvery);  // (bitwise the same results, faster steps)
  sim.set_pair_records(set.virial);  // (only the virial reads the pairs' forces)
  io::OutputFile out(opt.output, prov);
  std::unique_ptr<TrajectoryWriter> writer = start_output(opt, in, sim, out);

  const double dt = set.params.dt;
  const auto total_steps = static_cast<std::int64_t>(std::ceil(set.t_end / dt - 0.5));
  Checkpoints checkpoints(opt.checkpoint, out, sim, prov);
  const std::int64_t ck_every = opt.checkpoint_dt ? std::max<std::int64_t>(1, std::llround(*opt.checkpoint_dt / dt)) : 0;
  Progress progress(pmode, prov.tool, total_steps, sim.steps());
  SignalGuard signals;
  std::string stop;
  Work work{sim.list_builds(), sim.contacts_at_builds(), sim.step_times()};  // (Progress sums the grains in flight)
  using Clock = std::chrono::steady_clock;
  const auto loop_start = Clock::now();
  try {
    // (the clock from steps() and time(): system() would bring the dormant grains up to date)
    while (sim.steps() < total_steps && sim.in_flight() > 0) {
      sim.step();
      const auto output_start = Clock::now();
      const std::int64_t step = sim.steps();
      writer->scattered(sim.take_scattered());
      if (step % set.frame_every == 0) writer->frame(sim);
      if (ck_every && step % ck_every == 0) {
        writer->drain();
        checkpoints.write();
      }
      progress.update(step, sim.time(), sim.in_flight(), sim.in_flight());
      work.output += std::chrono::duration<double>(Clock::now() - output_start).count();
      work.add(sim);
      if (const int sig = g_signal.load()) {
        stop = fmt::format("interrupted by {} at step {} (t = {:.6g})", sig == SIGINT ? "SIGINT" : "SIGTERM", step, sim.time());
        break;
      }
    }
  } catch (const GuardError& e) {
    stop = e.what();
  }
  const double loop = std::chrono::duration<double>(Clock::now() - loop_start).count();
  const System& s = sim.system();
  const bool finished = stop.empty();
  const bool guard = !finished && g_signal.load() == 0;
  // The checkpoint holds the frames on the frame grid only, so that a resumed run writes the
  // same frames as one that never stopped; the output also gets the final state as a frame.
  writer->drain();
  if (!opt.checkpoint.empty() && !guard) checkpoints.write();
  if (s.step % set.frame_every != 0) writer->frame(sim);
  writer->drain();
  h5::write_attr(out.root(), "finished", static_cast<std::int64_t>(finished));
  h5::write_attr(out.root(), "stop_reason", finished ? std::string(sim.in_flight() ? "t_end" : "no grain in flight") : stop);
  if (!checkpoints.error().empty()) h5::write_attr(out.root(), "checkpoint_error", checkpoints.error());
  writer.reset();
  out.commit();
  progress.finish(s.step, s.time, sim.in_flight(), finished ? "done" : "stopped");
  if (pmode != Progress::Mode::none)
    std::fprintf(stderr, "%s: %s\n", prov.tool.c_str(),
                 summary(sim, set, progress.grain_steps(), work, loop).c_str());
  const std::string ck_failed = checkpoints.failure();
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
