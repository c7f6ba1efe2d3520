#pragma once
// Contact and wall kernels (docs/MODEL.md, "Contact law" and "Scene"): small value types with their
// parameters precomputed and static capability flags, pure functions of (parameters, geometry)
// returning forces. One kernel per law, used by grain-grain and grain-wall contacts alike.
// Units: d, m, u0 (forces in m u0^2/d, lengths in d).
#include <algorithm>
#include <cmath>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "dem/vec4.hpp"

namespace gj::dem {

using Vec3 = Eigen::Vector3d;

// Hookean spring with a linear dashpot along the normal:
//   F_n = k_n delta - eta_n (g . n),   force on i = F_n n,
// delta = d - r_ij the overlap, n = (r_i - r_j)/r_ij, g = v_i - v_j. Unclipped by default
// (F_n < 0 near the end of a contact); Clip = true applies max(F_n, 0).
template <bool Clip>
struct NormalHooke {
  double kn, eta_n;
  [[nodiscard]] double operator()(double delta, double g_n) const {
    const double f = kn * delta - eta_n * g_n;
    if constexpr (Clip) return std::max(f, 0.0);
    return f;
  }
};

// No tangential force: no history, no torque, no spin state anywhere in the loop.
struct Frictionless {
  static constexpr int history_size = 0;
  static constexpr bool needs_spin = false;
};

// Cundall-Strack tangential spring and dashpot with a Coulomb cap:
//   g_t = g - (g.n) n - (d/2)(w_i + w_j) x n    (tangential velocity at the contact point)
//   delta_t <- rotate(delta_t) + g_t dt          (kept in the tangent plane, |delta_t| kept)
//   F~_t = -k_t delta_t - eta_t g_t
//   if |F~_t| > mu max(F_n, 0): F_t = mu max(F_n, 0) F~_t/|F~_t| and delta_t is reset so that
//   -k_t delta_t - eta_t g_t = F_t (the spring holds the slipping force).
// Torque on i (and on j, for equal spheres): -(d/2) n x F_t.
struct CundallStrack {
  static constexpr int history_size = 3;
  static constexpr bool needs_spin = true;
  double kt, eta_t, mu;

  // Returns the tangential force on i; updates the spring in place. V: Vec3, or V4 (vec4.hpp).
  template <class V>
  V operator()(V& spring, const V& n, const V& g_t, double f_n, double dt) const {
    // Rotate the spring into the current tangent plane, keeping its length.
    const double len2 = dot(spring, spring);
    if (len2 > 0) {
      spring -= dot(spring, n) * n;
      const double proj2 = dot(spring, spring);
      if (proj2 > 0) spring *= std::sqrt(len2 / proj2);
    }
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

// What one contact gives particle i (j gets the opposite force and the same torque).
template <class V = Vec3>
struct ContactForce {
  V force = zero_vector<V>();
  V torque = zero_vector<V>();
  double overlap = 0;
};

// The whole contact law for a pair of spheres of diameter d at x_i, x_j (in contact when
// |x_i - x_j| < d). w_i, w_j are ignored by a frictionless law; a wall particle passes w_j = 0.
template <class Normal, class Tangential>
struct ContactLaw {
  Normal normal;
  Tangential tangential;
  static constexpr int history_size = Tangential::history_size;
  static constexpr bool needs_spin = Tangential::needs_spin;

  // Precondition: 0 < r2 < d^2 (the caller has found the pair in contact). V: Vec3, or V4
  // (vec4.hpp: bitwise the same results).
  template <class V>
  ContactForce<V> operator()(const V& r_ij, double r2, const V& v_ij, const V& w_sum, V* spring, double dt,
                             double d = 1.0) const {
    ContactForce<V> out;
    const double r = std::sqrt(r2);
    const V n = r_ij * (1.0 / r);  // one division, not three
    out.overlap = d - r;
    const double g_n = dot(v_ij, n);
    const double f_n = normal(out.overlap, g_n);
    out.force = f_n * n;
    if constexpr (needs_spin) {
      const V g_t = v_ij - g_n * n - (d / 2) * cross(w_sum, n);
      const V f_t = tangential(*spring, n, g_t, f_n, dt);
      out.force += f_t;
      out.torque = -(d / 2) * cross(n, f_t);
    }
    return out;
  }
};

// A wall particle's tether to its anchor: F = -k_p (x - x_anchor) - eta_p v.
struct Tether {
  double kp, eta_p;
  template <class V>  // Vec3, or V4 (vec4.hpp)
  [[nodiscard]] V operator()(const V& x, const V& anchor, const V& v) const {
    return -kp * (x - anchor) - eta_p * v;
  }
};

// A link between neighbouring wall particles a and b, a central spring-dashpot of rest length L:
//   F_a = -[k_p (|r_ab| - L) + eta_p (v_ab . u)] u,  u = r_ab/|r_ab|,  F_b = -F_a.
struct Link {
  double kp, eta_p;
  template <class V>  // Vec3, or V4 (vec4.hpp)
  [[nodiscard]] V operator()(const V& r_ab, const V& v_ab, double rest) const {
    const double r = std::sqrt(dot(r_ab, r_ab));  // (Eigen's norm())
    const V u = r_ab / r;
    return -(kp * (r - rest) + eta_p * dot(v_ab, u)) * u;
  }
};

}  // namespace gj::dem
