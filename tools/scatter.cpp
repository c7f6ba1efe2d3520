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
      " where one has a single seed (psi0_sem = 0: unweighted).",
      "scatter run1.h5 run2.h5 run3.h5 --tmin 60 --tmax 200 -o scatter.h5"};
  auto setup = [&](CLI::App& app) {
    app.add_option("trajectories", spec.inputs, "demrun trajectories (one per seed)")
        ->required()->check(CLI::ExistingFile);
    o_tmin = app.add_option("--tmin", tmin, "use grains scattered at t >= tmin [d/u0]")
                 ->check(gj::cli::finite());
    o_tmax = app.add_option("--tmax", tmax, "use grains scattered at t <= tmax [d/u0]")
                 ->check(gj::cli::finite());
    app.add_option("--bins", spec.bins, "bins of the psi and phi histograms")
        ->check(CLI::Range(1, 100000))->capture_default_str();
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
