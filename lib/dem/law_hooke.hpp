#pragma once
// Hookean contacts (docs/MODEL.md, "Contact law"): the spring-dashpot normal law, and the
// tangential laws registered with it in laws.cpp, none and Cundall-Strack.
#include <algorithm>
#include <cmath>

#include "dem/contact.hpp"

namespace gj::dem {

// Hookean spring with a linear dashpot along the normal:
//   F_n = k_n delta - eta_n (g . n),   force on i = F_n n,
// delta = d - r_ij the overlap, n = (r_i - r_j)/r_ij, g = v_i - v_j. Unclipped by default
// (F_n < 0 near the end of a contact); Clip = true applies max(F_n, 0).
template <bool Clip>
struct NormalHooke {
  static constexpr const char* name = "hooke";
  // In contact when r^2 < range2 (d = 1): lattice neighbours at exactly d (the incoming
  // crystal), whose distance is 1 within round-off, are not contacts.
  static constexpr double range2 = 1.0 - 2e-12;
  double kn, eta_n;
  [[nodiscard]] double operator()(double delta, double g_n) const {
    const double f = kn * delta - eta_n * g_n;
    if constexpr (Clip) return std::max(f, 0.0);
    return f;
  }
  template <class V>
  [[nodiscard]] double operator()(const ContactGeometry<V>& g) const {
    return (*this)(g.overlap, g.g_n);
  }
  // e and t_c of a head-on collision of two grains: the same at every speed (params.hpp).
  static constexpr bool linear = true;
  [[nodiscard]] Collision collision(double /*speed*/) const { return {restitution(kn, eta_n), contact_time(kn, eta_n)}; }
  // The same at every overlap.
  [[nodiscard]] PairMode mode(double /*overlap*/) const { return {kn, eta_n}; }
  static NormalHooke from(const DemParams::Resolved& p) { return {p.kn, p.eta_n}; }
  // The overlap whose spring energy equals the kinetic energy of relative speed v (reduced mass
  // m/2): k_n delta^2 / 2 = (m/2) v^2 / 2.
  [[nodiscard]] double overlap_for_speed(double v) const { return v / std::sqrt(2 * kn / 1.0); }  // (m = 1)
};

// No tangential force: no history, no torque, no spin state anywhere in the loop.
struct Frictionless {
  static constexpr const char* name = "none";
  static constexpr int history_size = 0;
  static constexpr bool needs_spin = false;
  static Frictionless from(const DemParams::Resolved& /*p*/) { return {}; }
};

// Cundall-Strack tangential spring and dashpot with a Coulomb cap:
//   g_t = g - (g.n) n - (d/2)(w_i + w_j) x n    (tangential velocity at the contact point)
//   delta_t <- rotate(delta_t) + g_t dt          (kept in the tangent plane, |delta_t| kept)
//   F~_t = -k_t delta_t - eta_t g_t
//   if |F~_t| > mu max(F_n, 0): F_t = mu max(F_n, 0) F~_t/|F~_t| and delta_t is reset so that
//   -k_t delta_t - eta_t g_t = F_t (the spring holds the slipping force).
// Torque on i (and on j, for equal spheres): -(d/2) n x F_t.
struct CundallStrack {
  static constexpr const char* name = "cundall-strack";
  static constexpr int history_size = 3;
  static constexpr bool needs_spin = true;
  double kt, eta_t, mu;
  static CundallStrack from(const DemParams::Resolved& p) { return {p.kt, p.eta_t, p.mu}; }

  // Returns the tangential force on i; updates the spring in place. V: Vec3, or V4 (vec4.hpp).
  template <class V>
  V operator()(V& spring, const ContactGeometry<V>& g, double f_n, double dt) const {
    return (*this)(spring, g.n, g.g_t, f_n, dt);
  }
  template <class V>
  V operator()(V& spring, const V& n, const V& g_t, double f_n, double dt) const {
    rotate_into_tangent_plane(spring, n);
    spring += g_t * dt;
    V f = -kt * spring - eta_t * g_t;
    const double cap = mu * std::max(f_n, 0.0);
    const double f2 = dot(f, f);
    if (f2 > cap * cap) {
      f *= (f2 > 0 ? cap / std::sqrt(f2) : 0.0);
      spring = -(f + eta_t * g_t) / kt;
    }
    return f;
  }
};

}  // namespace gj::dem
