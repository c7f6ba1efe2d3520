// meshstats: the flow fields near the target from demrun trajectories (docs/MODEL.md, "Where the flow
// is measured"), pooled over a time window and seeds, with standard errors over seeds.
#include "analysis/meshstats.hpp"
#include "cli/cli.hpp"
#include "io/atomic.hpp"
#include "io/tsv.hpp"

int main(int argc, char** argv) {
  gj::analysis::MeshStatsSpec spec;
  double tmin = 0, tmax = 0, dz = 0, r_tar = 0, slab_dz = 0;
  std::string tsv, output, mean_flow = "mesh";
  CLI::Option *o_tmin = nullptr, *o_tmax = nullptr, *o_dz = nullptr, *o_rtar = nullptr,
              *o_tsv = nullptr, *o_slab = nullptr;
  const gj::cli::ToolInfo info{
      "meshstats",
      "Measure the flow near the target: rings of width R_tar/5 on 0 < z < dz (five on the "
      "target and one outside it), pooled over a time window and over the trajectories given "
      "(one per seed, one scene), with standard errors over seeds. Writes n, phi, the mean "
      "velocity, T_r, T_theta, T_z, T_g, the stress tensor in (r, theta, z), P, D_rz, R (with "
      "spin) and the velocity distributions to FILE, and one row per ring to a TSV beside it. "
      "The trajectories need the per-particle virial (demrun --virial). An interrupted run (demrun's "
      "finished = 0) is used as far as its frames go (also into the default window), with one "
      "warning line, and counted in /parameters/meshstats inputs_unfinished (paths: "
      "unfinished_inputs). --mean-flow chooses the mean velocity v_bar subtracted from each grain's "
      "velocity (u = v - v_bar) in T_a, T_g, the kinetic stress, P, R and the distributions: mesh "
      "(default) the ring's mean pooled over the window and seeds, the mean in the mesh of the "
      "paper's definition; frame the ring's mean in each frame; slab the mean per ring and slab "
      "of height --slab-dz (default 1 d; it must divide dz), pooled over the window and seeds; "
      "fit a line a + b z per ring fitted over the window. v_bar, n, phi and D_rz are the mesh's "
      "whatever the choice; a non-default choice is recorded in /parameters/meshstats (mean_flow, "
      "slab_dz). Units: d, m, u0.",
      "meshstats run-s1.h5 run-s2.h5 --tmin 60 --tmax 170 -o mesh.h5"};
  auto setup = [&](CLI::App& app) {
    app.add_option("trajectories", spec.inputs, "demrun trajectories (TRAJ...), one per seed")
        ->required()
        ->check(CLI::ExistingFile);
    o_tmin = app.add_option("--tmin", tmin,
                            "start of the time window [d/u0] (default: t_imp + 50)")
                 ->check(gj::cli::finite());
    o_tmax = app.add_option("--tmax", tmax,
                            "end of the time window [d/u0] (default: t_imp + L/u0 - 30)")
                 ->check(gj::cli::finite());
    o_dz = app.add_option("--dz", dz, "height of the region above the target [d] (default 5 d)")
               ->check(gj::cli::positive());
    app.add_option("--rings", spec.rings, "number of rings of width R_tar/5")
        ->check(CLI::Range(1, 10000))
        ->capture_default_str();
    o_rtar = app.add_option("--r-tar", r_tar,
                            "target radius R_tar [d] (default: /parameters/wallgen diameter / 2)")
                 ->check(gj::cli::positive());
    app.add_option("--bins", spec.bins, "bins of the velocity distributions")
        ->check(CLI::Range(1, 100000))
        ->capture_default_str();
    app.add_option("--c-max", spec.c_max, "the distributions span -c_max < c < c_max")
        ->check(gj::cli::in_range(1e-6, 1000))
        ->capture_default_str();
    app.add_option("--mean-flow", mean_flow,
                   "the mean subtracted in u = v - v_bar: mesh (per ring), frame (per ring and "
                   "frame), slab (per ring and slab of --slab-dz), fit (linear in z per ring)")
        ->check(CLI::IsMember({"mesh", "frame", "slab", "fit"}))
        ->capture_default_str();
    o_slab = app.add_option("--slab-dz", slab_dz,
                            "height of the slabs of --mean-flow slab [d] (default 1 d; must "
                            "divide dz)")
                 ->check(gj::cli::positive());
    o_tsv = app.add_option("--tsv", tsv, "the TSV table (default: the output with .tsv)");
    gj::cli::add_output(app, output);
  };
  auto run = [&](const gj::io::Provenance& prov) {
    if (o_tmin->count()) spec.tmin = tmin;
    if (o_tmax->count()) spec.tmax = tmax;
    if (o_dz->count()) spec.dz = dz;
    if (o_rtar->count()) spec.r_tar = r_tar;
    if (o_tsv->count()) spec.tsv = tsv;
    if (o_slab->count()) spec.slab_dz = slab_dz;
    spec.mean_flow = gj::analysis::mean_flow_of(mean_flow);
    gj::io::check_paths(gj::io::named("trajectory", spec.inputs),
                        {{"-o", output}, {o_tsv->count() ? "--tsv" : "the TSV beside -o", spec.tsv.value_or(gj::io::tsv_beside(output))}});
    gj::analysis::run_meshstats(spec, output, prov);
  };
  return gj::cli::run_tool(argc, argv, info, setup, run);
}
