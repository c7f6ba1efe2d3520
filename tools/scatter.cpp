// scatter: scattering angle psi0, single-grain angles psi and the azimuthal anisotropy v_n of
// the grains thrown off the target (docs/MODEL.md, Scattering), pooled over seeds of one scene.
// v_n is normalised as v_n = <cos n phi> (v_0 = 1), not 2 <cos n phi>; phi is the azimuth of
// the grain's velocity from the y axis. Standard errors are over seeds (0 with one seed).
#include "analysis/scatter.hpp"
#include "cli/cli.hpp"
#include "io/atomic.hpp"
#include "io/tsv.hpp"
#include "theory/fit.hpp"

int main(int argc, char** argv) {
  gj::analysis::ScatterSpec spec;
  double tmin = 0, tmax = 0;
  std::string output;
  CLI::Option *o_tmin = nullptr, *o_tmax = nullptr;
  const gj::cli::ToolInfo info{
      "scatter",
      "Angular distribution of the scattered grains (the /scattered records of demrun "
      "trajectories, one file per seed of one scene; files of different scenes are refused). "
      "Writes /scatter: psi0 = atan2(<v_r>, <-v_z>) (direction of the mean ejected momentum, "
      "v_r radial about the z axis), the single-grain angles psi = arccos(-v_z/|v|) with their "
      "mean and histogram, the azimuthal distribution dN/dphi (phi = azimuth of the VELOCITY "
      "from the y axis) and v_n = <cos n phi>, n = 0..4. NORMALISATION: v_n = <cos n phi> "
      "(v_0 = 1), so dN/dphi = (N/2pi)(1 + 2 sum v_n cos n phi); not 2<cos n phi>. Values are "
      "pooled over all grains; *_sem are standard errors over seeds (0 with one seed). Also "
      "records X = D_tar/D_jet and the eccentricity, and writes a one-row TSV beside the output. "
      "An interrupted run (demrun's finished = 0) is used with what it recorded, with one warning "
      "line, and counted in /parameters/scatter inputs_unfinished (paths: unfinished_inputs). "
      "fitkin psi0 fits psi0(X) to scatter outputs at " + std::to_string(gj::theory::kPsi0Constants) +
      " or more distinct X, " + std::to_string(gj::theory::fit_points_needed(gj::theory::kPsi0Constants, true)) +
      " or more in all where each pools 2 or more seeds (psi0_sem > 0, a weighted fit), " +
      std::to_string(gj::theory::fit_points_needed(gj::theory::kPsi0Constants, false)) +
      " where one has a single seed (psi0_sem = 0: unweighted). "
      "WHICH psi0: the paper defines neither the grains that count nor the measure, so every run "
      "also writes each candidate /scatter/candidates/psi0_<estimator>_<selection> (value, _sem "
      "over seeds, _sem_grains, _seed) and kept_fraction, the share of grains with psi > "
      "--min-psi; --select and --estimator only choose the one written as /scatter/psi0 (what "
      "fitkin psi0 fits), and /parameters/scatter records them. The default, the mean momentum "
      "direction over all grains, is the definition of docs/MODEL.md; it goes to 0 for a vanishing target, where every grain passes "
      "undeflected. peak and peak_omega are the maxima of dN/dpsi and of dN/dOmega = dN/(2 pi sin "
      "psi dpsi), smoothed with a Gaussian of one bin's width (pi/--bins) and refined by a "
      "parabola. Angles are not folded: grains thrown back give psi0 > pi/2.",
      "scatter run1.h5 run2.h5 run3.h5 --tmin 60 --tmax 200 -o scatter.h5\n  "
      "scatter run1.h5 run2.h5 --select deflected --min-psi 0.1 --estimator peak -o scatter.h5"};
  auto setup = [&](CLI::App& app) {
    app.add_option("trajectories", spec.inputs, "demrun trajectories (one per seed)")
        ->required()->check(CLI::ExistingFile);
    o_tmin = app.add_option("--tmin", tmin, "use grains scattered at t >= tmin [d/u0]")
                 ->check(gj::cli::finite());
    o_tmax = app.add_option("--tmax", tmax, "use grains scattered at t <= tmax [d/u0]")
                 ->check(gj::cli::finite());
    app.add_option("--bins", spec.bins, "bins of the psi and phi histograms")
        ->check(CLI::Range(1, 100000))->capture_default_str();
    app.add_option("--select", spec.choice.select,
                   "grains psi0 is taken over: all, or deflected (psi > --min-psi, deflected by the "
                   "target rather than passing it)")
        ->check(CLI::IsMember(gj::analysis::kScatterSelections))->capture_default_str();
    app.add_option("--min-psi", spec.choice.min_psi,
                   "deflected grains: psi = arccos(-v_z/|v|) > min_psi [rad], in [0, pi)")
        ->check(gj::cli::finite())->capture_default_str();
    app.add_option("--estimator", spec.choice.estimator,
                   "psi0 of the selection: mean = atan2(<v_r>, <-v_z>), peak = argmax dN/dpsi, "
                   "peak_omega = argmax dN/dOmega, median = median of psi")
        ->check(CLI::IsMember(gj::analysis::kScatterEstimators))->capture_default_str();
    app.add_option("--direction", spec.direction,
                   "each grain's direction: velocity (as it left the zone) or position (the unit "
                   "vector from the target's centre to where it left the zone: the far-field "
                   "direction, nearer the velocity's the larger demrun's --margin-r)")
        ->check(CLI::IsMember({"velocity", "position"}))->capture_default_str();
    gj::cli::add_output(app, output);
  };
  auto run = [&](const gj::io::Provenance& prov) {
    if (o_tmin->count()) spec.tmin = tmin;
    if (o_tmax->count()) spec.tmax = tmax;
    gj::io::check_paths(gj::io::named("trajectory", spec.inputs),
                        {{"-o", output}, {"the TSV beside -o", gj::io::tsv_beside(output)}});
    gj::analysis::run_scatter(spec, output, prov);
  };
  return gj::cli::run_tool(argc, argv, info, setup, run);
}
