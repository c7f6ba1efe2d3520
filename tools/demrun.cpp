// demrun: the DEM run (docs/MODEL.md: contact law, tethered wall, AB2), jet + wall -> trajectory.
#include <set>

#include "cli/cli.hpp"
#include "core/error.hpp"
#include "io/atomic.hpp"
#include "dem/laws.hpp"
#include "run/demrun.hpp"

namespace {
// The options a resumed run accepts: where it writes, how far it goes, how it reports.
const std::set<std::string> kResumable = {"--resume", "--t-end",    "--checkpoint", "--checkpoint-dt",
                                          "--output", "--progress", "--threads",    "--thread-policy", "--config"};
}  // namespace

int main(int argc, char** argv) {
  gj::dem::RunOptions o;
  double eta_n = 0, e = 0, kt = 0, eta_t = 0, eta_p = 0, dt = 0, t_end = 0, ck_dt = 0, zone = 0;
  std::string integrator = "ab2", tangential;
  std::vector<double> gravity;
  CLI::Option *o_eta_n = nullptr, *o_e = nullptr, *o_kt = nullptr, *o_eta_t = nullptr,
              *o_eta_p = nullptr, *o_dt = nullptr, *o_t_end = nullptr, *o_ck_dt = nullptr,
              *o_zone = nullptr, *o_gravity = nullptr, *o_threads = nullptr, *o_tangential = nullptr;
  const gj::cli::ToolInfo info{
      "demrun",
      "Run the discrete-element simulation of a jet hitting a target: Hookean spring-dashpot "
      "normal contacts (unclipped; --normal hertz: Hertzian), Cundall-Strack friction with spin "
      "when --mu > 0 (Mindlin with hertz), tethered "
      "and linked wall particles, second-order Adams-Bashforth (or velocity Verlet). Grains "
      "that leave the interaction zone (R_tar + --margin-r from the axis, or below -margin-z) "
      "are recorded in /scattered and leave the run. Units: d, m, u0; defaults of docs/MODEL.md.",
      "demrun --jet jet.h5 --wall wall.h5 --t-end 100 --virial -o traj.h5"};
  CLI::App* app_ = nullptr;
  auto setup = [&](CLI::App& app) {
    app_ = &app;
    using namespace gj::cli;
    app.add_option("--jet", o.jet, "grains: any H5MD file with /particles/grains (jetgen's output)");
    app.add_option("--wall", o.wall, "the target (wallgen's output); none: no wall code runs");
    add_output(app, o.output);
    o_t_end = app.add_option("--t-end", t_end, "end time [d/u0] (default 250; also ends when no grain is in flight)")
                  ->check(positive());
    app.add_option("--frame-dt", o.frame_dt, "time between frames [d/u0]")->check(positive())->capture_default_str();
    o_dt = app.add_option("--dt", dt, "time step [d/u0] (default 0.02 t_c; refused above the stability bound)")
               ->check(positive());
    app.add_option("--normal", o.params.normal,
                   "normal contact law (docs/MODEL.md, \"Contact law\"): hooke (spring-dashpot) or hertz (the "
                   "same times sqrt(delta R_eff), LAMMPS gran/hertz/history); compiled: " + gj::dem::compiled_laws())
        ->check(CLI::IsMember(gj::dem::normal_laws()))->capture_default_str();
    o_tangential = app.add_option("--tangential", tangential,
                                  "tangential contact law (default: the normal law's own; --mu 0 always means none)")
                       ->check(CLI::IsMember(gj::dem::tangential_laws()));
    app.add_option("--mu", o.params.mu, "Coulomb friction coefficient (0: frictionless, no spin)")
        ->check(in_range(0, 10))->capture_default_str();
    o_e = app.add_option("--e", e, "normal restitution coefficient (sets eta_n)")->check(above(0, 1));
    o_eta_n = app.add_option("--eta-n", eta_n, "normal dashpot [m u0/d] (default 2.88: e = 0.75)")->check(non_negative());
    o_e->excludes(o_eta_n);
    app.add_option("--kn", o.params.kn, "normal spring [m u0^2/d^2]")->check(positive())->capture_default_str();
    o_kt = app.add_option("--kt", kt, "tangential spring [m u0^2/d^2] (default 0.2 kn)")->check(non_negative());
    o_eta_t = app.add_option("--eta-t", eta_t, "tangential dashpot [m u0/d] (default 0.5 eta_n)")->check(non_negative());
    app.add_option("--kp", o.params.kp, "wall tether and link spring [m u0^2/d^2]")->check(non_negative())->capture_default_str();
    o_eta_p = app.add_option("--eta-p", eta_p, "wall tether and link dashpot [m u0/d] (default 5 eta_n)")->check(non_negative());
    app.add_flag("--clip", o.params.clip, "clip the normal force at zero (docs/MODEL.md: off)");
    o_gravity = app.add_option("--gravity", gravity, "gravity on the grains, 3 components [u0^2/d]")->expected(3)->check(finite());
    app.add_option("--integrator", integrator, "ab2 (Adams-Bashforth 2, the default) or vv (velocity Verlet)")
        ->check(CLI::IsMember({"ab2", "vv"}))->capture_default_str();
    app.add_option("--skin", o.params.skin, "Verlet-list skin [d]")->check(above(0, 2))->capture_default_str();
    app.add_option("--wake-tol", o.params.wake_tol,
                   "the incoming crystal is left out of the force loop (moved rigidly) until grains within "
                   "--wake-margin of it deviate from its velocity by more than this fraction of its speed; "
                   "0 computes every grain")
        ->check(in_range(0, 0.01))->capture_default_str();
    app.add_option("--wake-margin", o.params.wake_margin, "distance ahead of the disturbance at which the crystal wakes [d]")
        ->check(in_range(2.5, 1000))->capture_default_str();
    app.add_flag("--virial", o.virial, "write the per-grain contact virial (meshstats needs it)");
    app.add_option("--virial-wall", o.virial_wall,
                   "1: the grain-wall contacts give their grain half of their virial (the default); "
                   "0: grain pairs only, a reading of the paper's sum over the particles in a mesh "
                   "(recorded as virial_wall = 0)")
        ->needs("--virial")->capture_default_str();
    app.add_flag("--float32", o.float32, "store frames in single precision");
    app.add_option("--margin-r", o.margin_r, "zone radius beyond the target rim [d]")->check(non_negative())->capture_default_str();
    app.add_option("--margin-z", o.margin_z, "zone floor below the target surface [d]")->check(non_negative())->capture_default_str();
    o_zone = app.add_option("--zone-radius", zone, "zone radius from the axis [d] (overrides R_tar + margin-r)")->check(positive());
    app.add_option("--overlap-limit", o.overlap_limit, "stop the run when an overlap exceeds this [d]")
        ->check(above(0, 0.5))->capture_default_str();
    app.add_option("--checkpoint", o.checkpoint, "write the complete state here at the end, on SIGINT/SIGTERM and every --checkpoint-dt");
    o_ck_dt = app.add_option("--checkpoint-dt", ck_dt, "time between checkpoints [d/u0]")->check(positive());
    app.add_option("--resume", o.resume, "continue a run from its checkpoint (scene and parameters come from it)");
    app.add_option("--progress", o.progress, "auto (a bar on a terminal, log lines otherwise), bar, log, or none (nothing but "
                   "notes, warnings and errors); all but none end with a one-line summary")
        ->check(CLI::IsMember({"auto", "bar", "log", "none"}))->capture_default_str();
    o_threads = add_threads(app, o.threads);
    app.add_option("--thread-policy", o.thread_policy,
                   "adaptive: times the steps and runs them on one thread while that is faster (another program "
                   "busy on a core); fixed: always all --threads. Bitwise the same results")
        ->check(CLI::IsMember({"adaptive", "fixed"}))->capture_default_str();
  };
  auto run = [&](const gj::io::Provenance& prov) {
    // A resumed run takes its scene and parameters from the checkpoint: any other option would
    // be recorded in the command line and silently ignored.
    if (!o.resume.empty())
      for (const CLI::Option* opt : app_->get_options())
        if (opt->count() && !kResumable.count(opt->get_name()))
          throw gj::UsageError(opt->get_name() + " cannot change on --resume (the run goes on with its "
                               "checkpoint's scene and parameters)");
    if (o_e->count()) o.params.e = e;
    if (o_tangential->count()) o.params.tangential = tangential;
    if (o_eta_n->count()) o.params.eta_n = eta_n;
    if (o_kt->count()) o.params.kt = kt;
    if (o_eta_t->count()) o.params.eta_t = eta_t;
    if (o_eta_p->count()) o.params.eta_p = eta_p;
    if (o_dt->count()) o.params.dt = dt;
    if (o_t_end->count()) o.t_end = t_end;
    if (o_ck_dt->count()) o.checkpoint_dt = ck_dt;
    if (o_zone->count()) o.zone_radius = zone;
    if (!o_threads->count()) o.threads = gj::cli::threads_default(o.threads);
    if (o_gravity->count()) o.params.gravity = Eigen::Vector3d(gravity[0], gravity[1], gravity[2]);
    o.params.integrator = gj::dem::parse_integrator(integrator);
    // Before any work: a --checkpoint over the --resume file it continues is the usual resume.
    gj::io::check_paths({{"--jet", o.jet}, {"--wall", o.wall}, {"--resume", o.resume}},
                        {{"-o", o.output}, {"--checkpoint", o.checkpoint}}, {{"--checkpoint", "--resume"}});
    gj::dem::run_demrun(o, prov);
  };
  return gj::cli::run_tool(argc, argv, info, setup, run);
}
