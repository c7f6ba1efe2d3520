// fitkin: kinetic theory and fits (docs/MODEL.md, "Kinetic theory to compare with (fitkin)").
//   fitkin theory --e E --phi LIST        table of chi, P/(nT), eta* (TSV on stdout)
//   fitkin ebar --e E --mu M [--full [--beta0 B]]   e_bar = e - (pi/2) mu + (9/2) mu^2, or the
//                                         full Jenkins-Zhang value
//   fitkin psi0 SCATTER... -o fit.h5      fit of psi0(X)
//   fitkin eos|viscosity|yield MESH... -o FILE   meshstats outputs against the theory
#include <iostream>

#include "cli/cli.hpp"
#include "io/atomic.hpp"
#include "theory/fitkin.hpp"
#include "theory/kinetic.hpp"

int main(int argc, char** argv) {
  gj::theory::TheorySpec theory;
  gj::theory::EbarSpec ebar;
  gj::theory::Psi0FitSpec psi0;
  gj::theory::MeshSpec eos, visc, yield;
  std::string out_psi0, out_eos, out_visc, out_yield;
  CLI::App *c_theory = nullptr, *c_ebar = nullptr, *c_psi0 = nullptr, *c_eos = nullptr,
           *c_visc = nullptr, *c_yield = nullptr;
  const gj::cli::ToolInfo info{
      "fitkin",
      "Compare with the kinetic theory of dense granular gases and fit the scattering angle. "
      "The theory is evaluated at e for frictionless runs (mu = 0) and at the effective "
      "e_bar = e - (pi/2) mu + (9/2) mu^2 (Jenkins & Zhang 2002, small-friction expansion) "
      "otherwise. Subcommands with -o write HDF5 and a TSV beside it (FILE.tsv, and "
      "FILE.theory.tsv or FILE.curve.tsv). Run 'fitkin SUBCOMMAND --help' for each one.",
      "fitkin theory --e 0.75 --phi 0.1,0.3,0.5"};
  auto setup = [&](CLI::App& app) {
    app.require_subcommand(1);
    c_theory = app.add_subcommand("theory", "print chi, P/(nT) = 1 + 2 phi (1+e) chi and eta* "
                                            "(Garzo-Dufty, docs/MODEL.md) at each phi, as TSV on stdout");
    c_theory->add_option("--e", theory.e, "normal restitution coefficient")
        ->required()->check(gj::cli::in_range(0, 1));
    c_theory->add_option("--phi", theory.phi, "packing fractions, comma-separated, in [0, 0.64)")
        ->required()->delimiter(',')->check(gj::cli::below(0, gj::theory::kPhiJam));
    gj::cli::set_example(*c_theory, "fitkin theory --e 0.75 --phi 0.1,0.3,0.5");

    c_ebar = app.add_subcommand(
        "ebar",
        "print the effective restitution coefficient of frictional grains (Jenkins & Zhang 2002, "
        "Phys. Fluids 14, 1228). By default the small-friction expansion "
        "e_bar = e - (pi/2) mu + (9/2) mu^2 that the comparisons use (docs/MODEL.md). With --full the "
        "full expression: mu0 = 7 (1+e) mu / (2 (1+beta0)), q = pi/2 - atan(mu0), "
        "a1 = (mu/mu0)[2 mu0 q + 2 mu0^2/(1+mu0^2) (1 - 2 mu/mu0)], "
        "a2 = (5/2)(mu/mu0)[mu0 q + (mu0^2 - mu0^4)/(1+mu0^2)^2], b1 = mu^2/(1+mu0^2), "
        "b2 = (1/2)(mu/mu0)[mu0 q + mu0^2/(1+mu0^2)], e_bar = e - (a1 - a2 b1/b2)/2. It "
        "agrees with the expansion to O(mu^3) (they differ by O(mu^4)) and departs from it "
        "once mu0 is not small (e = 0.75, mu = 0.2: mu0 = 1.225, 0.5670641 against 0.6158407). "
        "See docs/ANALYSIS.md for the derivation.");
    c_ebar->add_option("--e", ebar.e, "normal restitution coefficient")
        ->required()->check(gj::cli::in_range(0, 1));
    c_ebar->add_option("--mu", ebar.mu, "friction coefficient, >= 0; e_bar must come out in [0, 1] "
                                        "(the expansion: mu <= 0.468 at e = 0.75)")
        ->required()->check(gj::cli::non_negative());
    CLI::Option* o_full = c_ebar->add_flag(
        "--full", ebar.full, "print the full Jenkins-Zhang value instead of the expansion");
    c_ebar->add_option("--beta0", ebar.beta0,
                       "with --full: tangential restitution of sticking contacts, in [-1, 1] "
                       "(-1 smooth, 0 the tangential contact velocity stops, 1 it reverses)")
        ->check(gj::cli::in_range(-1, 1))->needs(o_full)->capture_default_str();
    gj::cli::set_example(*c_ebar, "fitkin ebar --e 0.75 --mu 0.2 --full");

    c_psi0 = app.add_subcommand("psi0", "weighted Levenberg-Marquardt fit of psi0(X) = "
                                        "sqrt(C0'^2 (1 - exp(-C1^2 X^2/C0'^2))) + C2, C0' = C0 - C2, "
                                        "to scatter outputs at several X; weights 1/psi0_sem^2 "
                                        "(unweighted, covariance scaled by chi2/dof, if a sem is 0)");
    c_psi0->add_option("scatter", psi0.inputs, "scatter outputs (/scatter/X, psi0, psi0_sem)")
        ->required()->check(CLI::ExistingFile);
    c_psi0->add_option("--points", psi0.points, "points of the fitted curve")
        ->check(CLI::Range(2, 1000000))->capture_default_str();
    c_psi0->add_option("--sem", psi0.sem,
                       "weights 1/sem^2 from seeds (psi0_sem: the spread over seeds) or grains "
                       "(psi0_sem_grains: the per-grain standard error; steadier with few seeds)")
        ->check(CLI::IsMember({"seeds", "grains"}))->capture_default_str();
    c_psi0->add_option("--x", psi0.x,
                       "the abscissa: nominal (/scatter/X = D_tar/D_jet, wallgen's --diameter) or "
                       "built (/scatter/X_built, from the wall particles placed: at small D_tar "
                       "the lattice decides the target's size)")
        ->check(CLI::IsMember({"nominal", "built"}))->capture_default_str();
    c_psi0->add_option("--bootstrap", psi0.bootstrap,
                       "draws of a bootstrap over seeds for the constants' errors (each point's "
                       "per-seed psi0 resampled, the fit repeated; 0: none)")
        ->check(CLI::Range(0, 1000000))->capture_default_str();
    gj::cli::add_seed(*c_psi0, psi0.seed, "the bootstrap's draws");
    gj::cli::add_output(*c_psi0, out_psi0);
    gj::cli::set_example(*c_psi0, "fitkin psi0 scatter-X1.h5 scatter-X2.h5 scatter-X4.h5 -o fit.h5");

    auto mesh_cmd = [&](const char* name, const char* what, gj::theory::MeshSpec& s, std::string& o) {
      CLI::App* c = app.add_subcommand(name, what);
      c->add_option("mesh", s.inputs, "meshstats outputs (/mesh, /fields, /parameters/demrun)")
          ->required()->check(CLI::ExistingFile);
      gj::cli::add_output(*c, o);
      gj::cli::set_example(*c, std::string("fitkin ") + name + " mesh-f0.7.h5 mesh-f0.9.h5 -o " + name + ".h5");
      return c;
    };
    c_eos = mesh_cmd("eos", "measured P/(n T_g) and P_a/(n T_a) per ring against 1 + 2 phi (1+e) chi",
                     eos, out_eos);
    c_visc = mesh_cmd("viscosity",
                      "eta* per ring (0.2 R_tar < r < R_tar) from eta = -sigma_rz/D_rz (study's "
                      "convention; the Newtonian sigma_rz = -2 eta D_rz halves it, both written) "
                      "against Garzo-Dufty eta*; the sigma_rz-D_rz pairs and their naive slope",
                      visc, out_visc);
    c_yield = mesh_cmd("yield", "sigma_Y = sigma_rz + eta_kin D_rz per ring, with propagated errors",
                       yield, out_yield);
  };
  auto run = [&](const gj::io::Provenance& prov) {
    if (c_theory->parsed()) std::cout << gj::theory::theory_table(theory);
    if (c_ebar->parsed()) std::cout << gj::theory::ebar_text(ebar);
    // Each subcommand with -o writes FILE.h5 and two TSVs beside it.
    const auto check = [](const std::vector<std::string>& inputs, const std::string& out, bool is_psi0) {
      std::vector<gj::io::NamedPath> outs{{"-o", out}};
      for (const auto& t : gj::theory::tsvs_beside(out, is_psi0)) outs.push_back({"the TSV beside -o", t});
      gj::io::check_paths(gj::io::named("input", inputs), outs);
    };
    if (c_psi0->parsed()) check(psi0.inputs, out_psi0, true);
    if (c_eos->parsed()) check(eos.inputs, out_eos, false);
    if (c_visc->parsed()) check(visc.inputs, out_visc, false);
    if (c_yield->parsed()) check(yield.inputs, out_yield, false);
    if (c_psi0->parsed()) gj::theory::run_fit_psi0(psi0, out_psi0, prov);
    if (c_eos->parsed()) gj::theory::run_eos(eos, out_eos, prov);
    if (c_visc->parsed()) gj::theory::run_viscosity(visc, out_visc, prov);
    if (c_yield->parsed()) gj::theory::run_yield(yield, out_yield, prov);
  };
  return gj::cli::run_tool(argc, argv, info, setup, run);
}
