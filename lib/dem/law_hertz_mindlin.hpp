#pragma once
// Hertz-Mindlin contacts as LAMMPS's pair gran/hertz/history defines them (docs/MODEL.md,
// "Contact law"): the Hookean normal and tangential springs and dashpots, each multiplied by
// sqrt(delta R_eff). Registered in laws.cpp as --normal hertz with --tangential none or mindlin.
#include <cmath>

#include "dem/contact.hpp"

namespace gj::dem {

// Hertz (LAMMPS pair gran/hertz/history): the Hookean spring and dashpot times
// sqrt(delta R_eff), R_eff = R_i R_j/(R_i + R_j):
//   F_n = sqrt(delta R_eff) (k_n delta - eta_n (g . n)).
// LAMMPS writes the dashpot as m_eff gamma_n: eta_n = m_eff gamma_n. Clip as NormalHooke.
template <bool Clip>
struct NormalHertz {
  static constexpr const char* name = "hertz";
  static constexpr double range2 = 1.0 - 2e-12;  // as NormalHooke
  double kn, eta_n;
  template <class V>
  [[nodiscard]] double operator()(const ContactGeometry<V>& g) const {
    const double f = std::sqrt(g.overlap * g.r_eff) * (kn * g.overlap - eta_n * g.g_n);
    if constexpr (Clip) return std::max(f, 0.0);
    return f;
  }
  // Speed-dependent e and t_c: integrated (head_on) at the speed asked for; the undamped
  // contact time 3.2145 (m_eff/K)^(2/5) v^(-1/5), K = k_n sqrt(R_eff), sets the step.
  static constexpr bool linear = false;
  [[nodiscard]] Collision collision(double speed) const {
    const double m_eff = kMass / 2, K = kn * std::sqrt(kDiameter / 4);
    return head_on(*this, speed, 3.2145 * std::pow(m_eff / K, 0.4) * std::pow(speed, -0.2));
  }
  static NormalHertz from(const DemParams::Resolved& p) { return {p.kn, p.eta_n}; }
  // dF_n/d delta = (3/2) k_n sqrt(R_eff delta) (at rest), -dF_n/d g_n = eta_n sqrt(R_eff delta).
  [[nodiscard]] PairMode mode(double overlap) const {
    const double s = std::sqrt(overlap * 0.25);  // (R_eff = d/4, d = 1)
    return {1.5 * kn * s, eta_n * s};
  }
  // (2/5) k_n sqrt(R_eff) delta^(5/2) = (m/2) v^2 / 2.
  [[nodiscard]] double overlap_for_speed(double v) const {
    return std::pow(5 * 0.5 * v * v / (4 * kn * std::sqrt(0.25)), 0.4);  // (m = d = 1)
  }
};

// Mindlin as LAMMPS pair gran/hertz/history has it: Cundall-Strack's spring and dashpot times
// sqrt(delta R_eff), the spring kept as Cundall-Strack keeps it, the same Coulomb cap:
//   F~_t = -sqrt(delta R_eff) (k_t delta_t + eta_t g_t); on slip, delta_t is reset so that
//   this expression equals the capped force (LAMMPS's rescaling of its shear history).
struct Mindlin {
  static constexpr const char* name = "mindlin";
  static constexpr int history_size = 3;
  static constexpr bool needs_spin = true;
  double kt, eta_t, mu;
  static Mindlin from(const DemParams::Resolved& p) { return {p.kt, p.eta_t, p.mu}; }

  template <class V>
  V operator()(V& spring, const ContactGeometry<V>& g, double f_n, double dt) const {
    rotate_into_tangent_plane(spring, g.n);
    spring += g.g_t * dt;
    const double s = std::sqrt(g.overlap * g.r_eff);
    V f = -s * (kt * spring + eta_t * g.g_t);
    const double cap = mu * std::max(f_n, 0.0);
    const double f2 = dot(f, f);
    if (f2 > cap * cap) {
      f *= (f2 > 0 ? cap / std::sqrt(f2) : 0.0);
      spring = -(f * (1.0 / s) + eta_t * g.g_t) / kt;
    }
    return f;
  }
};

}  // namespace gj::dem
