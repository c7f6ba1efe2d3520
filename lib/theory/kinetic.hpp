#pragma once
// Kinetic theory of dense granular gases to compare the measured flow with
// (docs/MODEL.md, "Kinetic theory to compare with (fitkin)"). Small pure functions of the packing
// fraction phi and the normal restitution coefficient e; reduced units d = m = 1 unless given.
// Starred quantities are dimensionless (Garzo & Dufty 1999, Phys. Rev. E 59, 5895).
//
// Domain: 0 <= phi < phi_c = 0.64 and 0 <= e <= 1. Outside it the functions return NaN
// (chi diverges at phi_c), so that a table of measured rings can carry "no theory" cells.
namespace gj::theory {

inline constexpr double kPhiFreeze = 0.49;  // phi_f, where the Carnahan-Starling chi is cut over
inline constexpr double kPhiJam = 0.64;     // phi_c, random close packing, where chi diverges

// Radial distribution at contact (docs/MODEL.md, Kinetic theory):
//   chi = (1 - phi/2) / (1 - phi)^3                                        phi < phi_f,
//   chi = (1 - phi_f/2)(phi_c - phi_f) / ((1 - phi_f)^3 (phi_c - phi))     phi_f <= phi < phi_c.
// Continuous at phi_f by construction.
double chi(double phi);

// Equation of state (docs/MODEL.md, Kinetic theory): P / (n T) = 1 + 2 phi (1 + e) chi.
// The same ratio is the theory for each direction, P_a / (n T_a).
double pressure_ratio(double phi, double e);

// c* = 32 (1 - e)(1 - 2 e^2) / [81 - 17 e + 30 e^2 (1 - e)]  (fourth cumulant; c*(1) = 0).
double c_star(double e);

// zeta* = 5 chi (1 - e^2)(1 + 3 c*/32) / 12  (cooling rate; zero at e = 1).
double zeta_star(double phi, double e);

// nu_eta* = chi [1 - (1 - e)^2 / 4][1 - c*/64]  (collision frequency of the shear mode).
double nu_eta_star(double phi, double e);

// gamma* = 128 phi^2 chi (1 + e)(1 - c*/32) / (5 pi)  (collisional transfer, bulk-like part).
double gamma_star(double phi, double e);

// eta_k* = [1 - 2 (1 + e)(1 - 3 e) phi chi / 5] / (nu_eta* - zeta*/2)  (kinetic part).
double eta_k_star(double phi, double e);

// eta* = eta_k* [1 + 4 phi chi (1 + e) / 5] + 3 gamma* / 5.
// At e = 1 this is Enskog's dense-gas viscosity (1/chi)[(1 + 8 phi chi/5)^2 + 768 (phi chi)^2/(25 pi)].
double eta_star(double phi, double e);

// The dimensional viscosity of the study's convention sigma_rz = -eta D_rz (docs/MODEL.md):
//   eta_kin = (5 / (16 d^2)) sqrt(m T_g / pi) eta*(phi, e).
// The Newtonian convention sigma_rz = -2 eta D_rz has half this eta for the same stress.
double eta_kin(double phi, double e, double T_g, double m = 1.0, double d = 1.0);

// The scale that turns a viscosity into eta*: eta_0 = (5 / (16 d^2)) sqrt(m T_g / pi).
double eta_scale(double T_g, double m = 1.0, double d = 1.0);

// Effective restitution coefficient of frictional grains, the small-friction expansion of
// Jenkins & Zhang (2002, Phys. Fluids 14, 1228) (docs/MODEL.md, Kinetic theory):
//   e_bar = e - (pi/2) mu + (9/2) mu^2      (0.6158407 for e = 0.75, mu = 0.2).
// This is the value the comparisons use (docs/MODEL.md); e_bar_full below is the full expression.
double e_bar(double e, double mu);

// The full Jenkins-Zhang (2002) effective restitution coefficient of identical, frictional,
// nearly elastic spheres (Walton's collision model: normal restitution e, Coulomb friction mu,
// tangential restitution beta0 of sticking contacts), as implemented in SedFoam
// (kineticTheoryModel.C, "Frictional dissipation (Jenkins & Zhang (2002))", beta0 = 0 there)
// and re-derived in kinetic.cpp / docs/ANALYSIS.md:
//   mu0 = 7 (1 + e) mu / (2 (1 + beta0))          tan of the impact angle where sliding starts,
//   q   = pi/2 - atan(mu0),
//   a1  = (mu/mu0) [2 mu0 q + 2 mu0^2/(1 + mu0^2) (1 - 2 mu/mu0)],
//   a2  = (5/2)(mu/mu0) [mu0 q + (mu0^2 - mu0^4)/(1 + mu0^2)^2],
//   b1  = mu^2 / (1 + mu0^2),
//   b2  = (1/2)(mu/mu0) [mu0 q + mu0^2/(1 + mu0^2)],
//   e_bar_full = e - (a1 - a2 b1/b2) / 2.
// (2 mu0 q is the paper's pi mu0 (1 - (2/pi) atan mu0).) Limits: e at mu = 0 and at beta0 = -1;
// for mu -> infinity e - 2 r (1 - r), r = mu/mu0 = 2 (1 + beta0)/(7 (1 + e)) (all contacts stick).
// Its expansion in mu is e - (pi/2) mu + (9/2) mu^2 + 0 mu^3 + O(mu^4) whatever e and beta0:
// the O(mu^4) coefficient is -c^2 (9/2 - 2c/3), c = mu0/mu. Valid for nearly elastic grains
// (the energy balance sets 1 + e = 2 outside mu0) whose rotational temperature stays small.
// Domain: 0 <= e <= 1, mu >= 0, -1 <= beta0 <= 1; NaN outside.
struct JenkinsZhang {
  double mu0, a1, a2, b1, b2;  // as above; all 0 when there is no tangential impulse
  double e_bar;                // e - (a1 - a2 b1/b2)/2
};
JenkinsZhang jenkins_zhang(double e, double mu, double beta0 = 0.0);
double e_bar_full(double e, double mu, double beta0 = 0.0);

// The restitution coefficient the theory is evaluated at: e for frictionless grains (mu = 0),
// e_bar(e, mu) otherwise.
double effective_e(double e, double mu);

}  // namespace gj::theory
