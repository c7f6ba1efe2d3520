#pragma once
// What every contact law is built on (docs/MODEL.md, "Contact law"; ARCHITECTURE.md, "Adding a
// contact law"): the contact geometry each part of a law is given, the pair mode and head-on
// collision a normal law declares, and ContactLaw, which joins a normal and a tangential part.
// Units: d, m, u0 (forces in m u0^2/d, lengths in d).
#include <algorithm>
#include <cmath>
#include <limits>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "dem/params.hpp"
#include "dem/vec4.hpp"

namespace gj::dem {

using Vec3 = Eigen::Vector3d;

// What a contact law sees of one contact of particle i with j (in contact: the caller has
// checked the law's range). Both the normal and the tangential part get all of it.
template <class V>
struct ContactGeometry {
  double overlap;  // delta = d - r_ij
  V n;             // (x_i - x_j)/r_ij
  double g_n;      // (v_i - v_j) . n, the normal relative velocity
  V g_t;           // the tangential relative velocity at the contact point (zero without spin)
  double r_eff;    // R_i R_j/(R_i + R_j): d/4 for equal spheres
};

// A tangential spring carried from the last step, turned into the current tangent plane
// (normal n) with its length kept: what every history-carrying tangential law does first.
// V: Vec3, or V4 (vec4.hpp).
template <class V>
inline void rotate_into_tangent_plane(V& spring, const V& n) {
  const double len2 = dot(spring, spring);
  if (len2 > 0) {
    spring -= dot(spring, n) * n;
    const double proj2 = dot(spring, spring);
    if (proj2 > 0) spring *= std::sqrt(len2 / proj2);
  }
}

// A linearised pair contact, the relative coordinate obeying m_eff x'' = -k x - c x' (per
// contact: k = dF_n/d delta, c = -dF_n/d g_n, at a stated overlap). The dt bound and the
// default dt are computed from it (params.cpp).
struct PairMode {
  double k, c;
};

// A head-on collision of two grains (reduced mass m/2): the restitution coefficient and the
// contact time.
struct Collision {
  double e, t_c;
};

// The Collision of a normal law at relative speed `speed`, integrated numerically (RK4 on the
// relative coordinate, 20000 steps per estimated contact time, the exit crossing interpolated):
// for laws without a closed form. e = 0 and t_c = infinity when the grains do not part within
// 100 estimated contact times.
template <class Normal>
Collision head_on(const Normal& law, double speed, double t_estimate) {
  const double m_eff = kMass / 2, h = t_estimate / 20000;
  // state: overlap delta and its rate; g_n = -delta'
  auto accel = [&](double delta, double rate) {
    if (delta <= 0) return 0.0;
    const ContactGeometry<Eigen::Vector3d> g{delta, Eigen::Vector3d::UnitX(), -rate, Eigen::Vector3d::Zero(), kDiameter / 4};
    return -law(g) / m_eff;
  };
  double x = 0, v = speed, t = 0;
  for (long step = 0; step < 2000000; ++step) {
    const double k1x = v, k1v = accel(x, v);
    const double k2x = v + 0.5 * h * k1v, k2v = accel(x + 0.5 * h * k1x, v + 0.5 * h * k1v);
    const double k3x = v + 0.5 * h * k2v, k3v = accel(x + 0.5 * h * k2x, v + 0.5 * h * k2v);
    const double k4x = v + h * k3v, k4v = accel(x + h * k3x, v + h * k3v);
    const double x1 = x + h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x);
    const double v1 = v + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v);
    if (step > 0 && x1 <= 0) {
      const double f = x / (x - x1);  // the crossing, linearly between the two steps
      return {-(v + f * (v1 - v)) / speed, t + f * h};
    }
    x = x1, v = v1, t += h;
  }
  return {0.0, std::numeric_limits<double>::infinity()};
}

// What one contact gives particle i (j gets the opposite force and the same torque).
template <class V = Vec3>
struct ContactForce {
  V force = zero_vector<V>();
  V torque = zero_vector<V>();
  double overlap = 0;
};

// The whole contact law for a pair of spheres of diameter d at x_i, x_j (in contact when
// |x_i - x_j|^2 < Normal::range2). w_i, w_j are ignored by a frictionless law; a wall particle
// passes w_j = 0. Normal: a functor of the ContactGeometry giving F_n, with `name`, `range2`,
// `mode(overlap)` and `overlap_for_speed(v)`; Tangential: a functor (spring, geometry, F_n, dt)
// giving the tangential force, with `name`, `history_size` and `needs_spin` (docs/MODEL.md,
// "Contact law"; ARCHITECTURE.md, "Adding a contact law").
template <class Normal, class Tangential>
struct ContactLaw {
  Normal normal;
  Tangential tangential;
  static constexpr int history_size = Tangential::history_size;
  static constexpr bool needs_spin = Tangential::needs_spin;
  static constexpr double range2 = Normal::range2;

  // Precondition: 0 < r2 < range2 (the caller has found the pair in contact). V: Vec3, or V4
  // (vec4.hpp: bitwise the same results).
  template <class V>
  ContactForce<V> operator()(const V& r_ij, double r2, const V& v_ij, const V& w_sum, V* spring, double dt,
                             double d = 1.0) const {
    ContactForce<V> out;
    const double r = std::sqrt(r2);
    ContactGeometry<V> g{d - r, r_ij * (1.0 / r), 0.0, zero_vector<V>(), d / 4};  // (n: one division, not three)
    out.overlap = g.overlap;
    g.g_n = dot(v_ij, g.n);
    const double f_n = normal(g);
    out.force = f_n * g.n;
    if constexpr (needs_spin) {
      g.g_t = v_ij - g.g_n * g.n - (d / 2) * cross(w_sum, g.n);
      const V f_t = tangential(*spring, g, f_n, dt);
      out.force += f_t;
      out.torque = -(d / 2) * cross(g.n, f_t);
    }
    return out;
  }
};

}  // namespace gj::dem
