#pragma once
// fitkin: the measured flow and scattering against kinetic theory and the psi0(X) fit
// (docs/MODEL.md, "Kinetic theory to compare with (fitkin)"). One function per subcommand; each
// validates all its inputs before it writes anything, and writes HDF5 plus TSV beside it.
//
// Conventions (see also docs/ANALYSIS.md):
// - The theory is evaluated at e for frictionless inputs (/parameters/demrun mu = 0) and at
//   e_bar = e - (pi/2) mu + (9/2) mu^2 otherwise (computed, never taken as a constant). An e_bar
//   outside [0, 1] (mu too large for the expansion) is refused.
// - Standard errors of derived quantities are propagated from the meshstats sems to first order,
//   as if the inputs were independent (correlations between fields are not known per ring).
// - Viscosity: the study's convention sigma_rz = -eta D_rz, eta* = eta / eta_0 with
//   eta_0 = (5/(16 d^2)) sqrt(m T_g / pi) (d, m from /parameters/units); the Newtonian
//   convention sigma_rz = -2 eta D_rz gives half that eta*. The theory's eta*(phi, e) is
//   compared with the study's convention (docs/MODEL.md). sigma_rz is sigma[ring][r][z] (row r,
//   column z) of meshstats' (r, theta, z) tensor.
#include <cstdint>
#include <string>
#include <vector>

#include "io/h5md.hpp"

namespace gj::theory {

// fitkin theory: the table "phi chi pressure eta_star ..." (TSV text with its header).
struct TheorySpec {
  double e = 0.75;
  std::vector<double> phi;
  void validate() const;
};
std::string theory_table(const TheorySpec& spec);

// fitkin ebar: e_bar(e, mu) as text (one line): the small-friction expansion, or with full the
// full Jenkins-Zhang value e_bar_full(e, mu, beta0) (kinetic.hpp). A value outside [0, 1] is
// refused (InputError), as the comparisons refuse it: the expansion leaves [0, 1] once mu is not
// small (e = 0.75: mu > 0.468).
struct EbarSpec {
  double e = 0.75;
  double mu = 0.2;
  bool full = false;   // the full Jenkins-Zhang expression instead of the expansion
  double beta0 = 0.0;  // tangential restitution of sticking contacts, in [-1, 1] (full only)
  void validate() const;
};
std::string ebar_text(const EbarSpec& spec);

// fitkin psi0: fit psi0(X) to scatter outputs (/scatter/X, psi0, psi0_sem).
struct Psi0FitSpec {
  std::vector<std::string> inputs;
  int points = 200;  // points of the fitted curve, X in [0, 1.25 max X]
  // The weights 1/sem^2: "seeds" (psi0_sem, the spread of the per-seed values) or "grains"
  // (psi0_sem_grains, the per-grain standard error, which few seeds cannot make noisy).
  std::string sem = "seeds";
  // Draws of a bootstrap over seeds (each point's per-seed psi0 resampled, the fit repeated):
  // parameter errors that hold with few seeds. 0: none.
  int bootstrap = 1000;
  std::uint64_t seed = 1;  // of the bootstrap's draws
  // The abscissa: "nominal" (/scatter/X = D_tar/D_jet, wallgen's --diameter) or "built"
  // (/scatter/X_built, the extent of the wall particles that were placed).
  std::string x = "nominal";
  void validate() const;
};
void run_fit_psi0(const Psi0FitSpec& spec, const std::string& output, const io::Provenance& prov);
// The TSVs written beside OUTPUT: fitkin psi0's FILE.tsv and FILE.curve.tsv, and the
// FILE.tsv and FILE.theory.tsv of eos, viscosity and yield (`psi0` false).
std::vector<std::string> tsvs_beside(const std::string& output, bool psi0);

// fitkin eos | viscosity | yield: meshstats outputs against the theory.
struct MeshSpec {
  std::vector<std::string> inputs;
  void validate() const;
};
void run_eos(const MeshSpec& spec, const std::string& output, const io::Provenance& prov);
void run_viscosity(const MeshSpec& spec, const std::string& output, const io::Provenance& prov);
void run_yield(const MeshSpec& spec, const std::string& output, const io::Provenance& prov);

}  // namespace gj::theory
