#pragma once
// demrun's physical and numerical parameters (docs/MODEL.md, "Contact law", "Time integration"),
// with the derived restitution coefficient, contact time and stability bound of the time step.
#include <optional>
#include <string>

#include <Eigen/Core>

#include "core/params.hpp"

namespace gj::dem {

enum class Integrator { ab2, vv };
Integrator parse_integrator(const std::string& name);
std::string to_string(Integrator i);

inline constexpr double kMass = 1.0;      // grain and wall particle mass m
inline constexpr double kDiameter = 1.0;  // grain and wall particle diameter d
inline constexpr double kInertia = kMass * kDiameter * kDiameter / 10;  // solid sphere

struct DemParams {
  // Contact law (every grain-grain and grain-wall contact): one of the compiled combinations
  // (laws.cpp). The coefficients below are the Hookean ones that the law uses as it defines.
  std::string normal = "hooke";            // hooke or hertz
  std::optional<std::string> tangential;   // default: the normal law's own friction (none if mu = 0)
  double kn = 4.98e2;                   // normal spring [m u0^2 / d^2]
  std::optional<double> eta_n;          // normal dashpot [m u0 / d] ...
  std::optional<double> e;              // ... or the restitution coefficient it implies
  std::optional<double> kt;             // tangential spring, default 0.2 kn
  std::optional<double> eta_t;          // tangential dashpot, default 0.5 eta_n
  double mu = 0.2;                      // Coulomb friction; 0: no tangential force, no spin
  bool clip = false;                    // clip the normal force at zero (off in docs/MODEL.md)
  // Wall tethers and links.
  double kp = 10.0;                     // [m u0^2 / d^2]
  std::optional<double> eta_p;          // default 5 eta_n
  // Integration.
  std::optional<double> dt;             // default 0.02 t_c (half the bound where that is smaller)
  Integrator integrator = Integrator::ab2;
  Eigen::Vector3d gravity = Eigen::Vector3d::Zero();
  double skin = 0.2;                    // Verlet-list skin [d]
  // The undisturbed incoming crystal is left out of the force loop until grains within
  // wake_margin of it deviate from its velocity by more than wake_tol of its speed (0: never).
  // 1e-4: the crystal's neglected motion carries 1e-8 of its kinetic energy (dem/dormant.cpp).
  double wake_tol = 1e-4;
  double wake_margin = 4.0;             // [d]

  // The values all of the above resolve to.
  struct Resolved {
    std::string normal = "hooke", tangential = "cundall-strack";  // tangential "none" when mu = 0
    double kn, eta_n, kt, eta_t, mu, kp, eta_p, dt, e, t_c;
    bool clip;
    Integrator integrator;
    Eigen::Vector3d gravity;
    double skin;
    double wake_tol, wake_margin;
    double dt_max;  // the stability bound of the time step
    std::string dt_rule;  // how dt was chosen
    // Laws whose e, t_c and stiffness depend on the contact (not linear): e and t_c are those of
    // a head-on collision at relative speed contact_speed (u0), dt_max and the default dt those
    // of the pair mode linearised at the overlap dt_overlap (the overlap guard's limit).
    bool linear = true;
    double contact_speed = 1.0, dt_overlap = 0.2;
  };
  // Checks every value (InputError naming the option) and the time step against the bound.
  // overlap_ref: the largest overlap a run allows (--overlap-limit), at which a law whose
  // stiffness grows with the overlap is at its stiffest.
  [[nodiscard]] Resolved resolve(bool has_wall = true, double overlap_ref = 0.2) const;
};

// Normal contact of two particles of mass m (reduced mass m/2), unclipped solution:
// omega0^2 = kn/m_eff, gamma = eta_n/(2 m_eff), omega = sqrt(omega0^2 - gamma^2),
// t_c = pi/omega, e = exp(-gamma t_c).
double restitution(double kn, double eta_n, double m_eff = kMass / 2);
double contact_time(double kn, double eta_n, double m_eff = kMass / 2);
// The dashpot that gives restitution e: eta_n = -2 m_eff ln(e) omega0 / sqrt(pi^2 + ln(e)^2).
double eta_for_restitution(double kn, double e, double m_eff = kMass / 2);

// Spectral radius of one step of the integrator on x'' = -k x - c x' (per unit mass).
double amplification(Integrator integ, double k, double c, double dt);
// The largest dt whose spectral radius stays below 1 + 1e-4 per step, for one such mode.
double stable_dt(Integrator integ, double k, double c);
// The stability bound of a scene: the smallest stable_dt over its stiffest modes (see
// docs in params.cpp: a contact pair, a grain caged by 12 contacts, a linked wall particle).
// vv_omega_dt: velocity Verlet's limit on omega dt for the stiffest mode (its amplitudes grow
// on the way to its linear bound; params.cpp).
double stability_bound(Integrator integ, double kn, double eta_n, double kp, double eta_p,
                       bool has_wall, double vv_omega_dt = 1.2);
// The same for a resolved parameter set, its contact law's pair mode at r.dt_overlap (laws.cpp).
double stability_bound(const DemParams::Resolved& r, bool has_wall);

Parameters as_parameters(const DemParams::Resolved& r);

// The tangential law a normal law takes when --tangential is not given (and mu > 0).
std::string default_tangential(const std::string& normal);

}  // namespace gj::dem
