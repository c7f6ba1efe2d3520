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
  // Contact law (every grain-grain and grain-wall contact).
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
  // 1e-4: the crystal's neglected motion carries 1e-8 of its kinetic energy (simulation.cpp).
  double wake_tol = 1e-4;
  double wake_margin = 4.0;             // [d]

  // The values all of the above resolve to.
  struct Resolved {
    double kn, eta_n, kt, eta_t, mu, kp, eta_p, dt, e, t_c;
    bool clip;
    Integrator integrator;
    Eigen::Vector3d gravity;
    double skin;
    double wake_tol, wake_margin;
    double dt_max;  // the stability bound of the time step
    std::string dt_rule;  // how dt was chosen
  };
  // Checks every value (InputError naming the option) and the time step against the bound.
  [[nodiscard]] Resolved resolve(bool has_wall = true) const;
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
double stability_bound(Integrator integ, double kn, double eta_n, double kp, double eta_p,
                       bool has_wall);

Parameters as_parameters(const DemParams::Resolved& r);

}  // namespace gj::dem
