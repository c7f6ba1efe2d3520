#include "dem/params.hpp"

#include <cmath>
#include <complex>

#include <Eigen/Eigenvalues>

#include "core/error.hpp"
#include "dem/contact.hpp"
#include "dem/laws.hpp"

namespace gj::dem {

namespace {
constexpr double kPi = 3.14159265358979323846;
// Growth per step tolerated at the bound: AB2 is weakly unstable on undamped oscillations
// (|zeta| ~ 1 + (omega dt)^4 / 8), so "stable" means growth below this per step (0.1 % per
// contact at the bound), and decay wherever the dashpots damp faster than that.
constexpr double kGrowthTolerance = 1e-4;
}  // namespace

Integrator parse_integrator(const std::string& name) {
  if (name == "ab2") return Integrator::ab2;
  if (name == "vv") return Integrator::vv;
  fail("--integrator '{}' is unknown (choose ab2 or vv)", name);
}

std::string to_string(Integrator i) { return i == Integrator::ab2 ? "ab2" : "vv"; }

double restitution(double kn, double eta_n, double m_eff) {
  const double w0sq = kn / m_eff, gamma = eta_n / (2 * m_eff);
  if (gamma * gamma >= w0sq) return 0.0;  // overdamped: the grains do not separate
  return std::exp(-gamma * contact_time(kn, eta_n, m_eff));
}

double contact_time(double kn, double eta_n, double m_eff) {
  const double w0sq = kn / m_eff, gamma = eta_n / (2 * m_eff);
  if (gamma * gamma >= w0sq) return std::numeric_limits<double>::infinity();
  return kPi / std::sqrt(w0sq - gamma * gamma);
}

double eta_for_restitution(double kn, double e, double m_eff) {
  const double le = std::log(e);
  return -2 * m_eff * le * std::sqrt(kn / m_eff) / std::sqrt(kPi * kPi + le * le);
}

double amplification(Integrator integ, double k, double c, double dt) {
  // Eigenvalues lambda of the first-order system (x, v)' = [[0, 1], [-k, -c]] (x, v).
  using C = std::complex<double>;
  const C disc = std::sqrt(C(c * c - 4 * k, 0));
  const C lambdas[2] = {(-c + disc) / 2.0, (-c - disc) / 2.0};
  if (integ == Integrator::ab2) {
    // AB2: zeta^2 - (1 + 3/2 z) zeta + z/2 = 0 with z = lambda dt.
    double rho = 0;
    for (const C& l : lambdas) {
      const C z = l * dt;
      const C b = 1.0 + 1.5 * z;
      const C s = std::sqrt(b * b - 2.0 * z);
      rho = std::max({rho, std::abs((b + s) / 2.0), std::abs((b - s) / 2.0)});
    }
    return rho;
  }
  // Velocity Verlet with the dashpot evaluated at the half-step velocity (as in the stepper):
  //   v' = v + dt/2 a(x, v); x1 = x + dt v'; v1 = v' + dt/2 a(x1, v').
  Eigen::Matrix2d m;
  for (int col = 0; col < 2; ++col) {
    double x = col == 0 ? 1 : 0, v = col == 1 ? 1 : 0;
    const double vh = v + dt / 2 * (-k * x - c * v);
    const double x1 = x + dt * vh;
    const double v1 = vh + dt / 2 * (-k * x1 - c * vh);
    m.col(col) << x1, v1;
  }
  return m.eigenvalues().cwiseAbs().maxCoeff();
}

double stable_dt(Integrator integ, double k, double c) {
  // Bisection between a step that is surely stable and one that is surely not.
  const double scale = 1 / (std::sqrt(k) + c);
  double lo = 1e-6 * scale, hi = 4 * scale;
  if (amplification(integ, k, c, lo) > 1 + kGrowthTolerance) return 0;
  while (amplification(integ, k, c, hi) <= 1 + kGrowthTolerance) hi *= 2;
  for (int it = 0; it < 100; ++it) {
    const double mid = 0.5 * (lo + hi);
    (amplification(integ, k, c, mid) <= 1 + kGrowthTolerance ? lo : hi) = mid;
  }
  return lo;
}

double stability_bound(Integrator integ, double kn, double eta_n, double kp, double eta_p,
                       bool has_wall, double vv_omega_dt) {
  // The stiffest modes of the scene, per unit mass, each checked on its own (a stiff spring can
  // turn an overdamped mode into a milder oscillatory one, so combinations do not replace them):
  //  - a contact pair: relative motion with reduced mass m/2: k = 2 kn/m, c = 2 eta_n/m;
  //  - a grain caged by 12 contacts (fcc): the stiffest lattice mode has k <= 8 kn/m
  //    (sum over the 12 bonds of n n^T = 4 I, times 2 for neighbours moving opposite), c alike;
  //  - the wall network: a particle on its tether and 6 in-plane links (sum of n n^T = 3 I in the
  //    plane, times 2): k <= 7 kp/m, c <= 7 eta_p/m; and the same touched by caged grains.
  double bound = std::min(stable_dt(integ, 2 * kn / kMass, 2 * eta_n / kMass),
                          stable_dt(integ, 8 * kn / kMass, 8 * eta_n / kMass));
  if (has_wall) {
    bound = std::min(bound, stable_dt(integ, 7 * kp / kMass, 7 * eta_p / kMass));
    bound = std::min(bound, stable_dt(integ, (7 * kp + 8 * kn) / kMass, (7 * eta_p + 8 * eta_n) / kMass));
  }
  // Velocity Verlet stays stable up to omega dt ~ 2, but its amplitudes grow as
  // 1/sqrt(1 - (omega dt/2)^2) on the way there (2.8x at its linear bound for the caged grain):
  // a jet then trips the overlap guard on impact. Its bound keeps that factor below 1.25 for the
  // stiffest mode (omega dt <= 1.2; about 0.19 t_c for the defaults). A law that stiffens with
  // the overlap (Hertz) asks for omega dt <= 0.6 (a factor 1.05) at its stiffest: there the
  // overshoot stiffens the contact in turn, and the stability suite's jet trips the guard at
  // 0.7 of the 1.2 bound (and runs at 0.5 of it).
  if (integ == Integrator::vv) {
    const double k_max = (8 * kn + (has_wall ? 7 * kp : 0.0)) / kMass;
    bound = std::min(bound, vv_omega_dt / std::sqrt(k_max));
  }
  return bound;
}

double stability_bound(const DemParams::Resolved& r, bool has_wall) {
  const PairMode m = contact_model(r)->mode(r.dt_overlap);
  return stability_bound(r.integrator, m.k, m.c, r.kp, r.eta_p, has_wall, r.linear ? 1.2 : 0.6);
}

DemParams::Resolved DemParams::resolve(bool has_wall, double overlap_ref) const {
  auto check = [](double v, bool ok, const char* opt, const char* want) {
    if (!std::isfinite(v) || !ok) fail("{} {:g} is out of range: {}", opt, v, want);
  };
  Resolved r{};
  r.normal = normal;
  const bool hooke = normal == "hooke";
  check(kn, kn > 0 && kn <= 1e9, "--kn", "must be in (0, 1e9]");
  r.kn = kn;
  if (eta_n && e) throw UsageError("give either --e or --eta-n, not both");
  if (e) {
    // (Hertz's restitution depends on the impact speed: no one eta_n gives one e.)
    if (!hooke) throw UsageError("--e sets eta_n for --normal hooke only; give --eta-n with --normal " + normal);
    check(*e, *e > 0 && *e <= 1, "--e", "must be in (0, 1]");
    r.eta_n = eta_for_restitution(kn, *e);
  } else if (eta_n && hooke) {
    check(*eta_n, *eta_n >= 0 && *eta_n < 2 * std::sqrt(kn * kMass / 2), "--eta-n",
          "must be >= 0 and below critical damping 2 sqrt(kn m/2)");
    r.eta_n = *eta_n;
  } else if (eta_n) {
    check(*eta_n, *eta_n >= 0 && *eta_n <= 1e6, "--eta-n", "must be in [0, 1e6]");
    r.eta_n = *eta_n;
  } else {
    r.eta_n = 2.88;
  }
  r.kt = kt.value_or(0.2 * kn);
  check(r.kt, r.kt >= 0 && r.kt <= 1e9, "--kt", "must be in [0, 1e9]");
  r.eta_t = eta_t.value_or(0.5 * r.eta_n);
  check(r.eta_t, r.eta_t >= 0 && r.eta_t <= 1e6, "--eta-t", "must be in [0, 1e6]");
  check(mu, mu >= 0 && mu <= 10, "--mu", "must be in [0, 10]");
  r.mu = mu;
  // --mu 0: no tangential force, whatever the law.
  r.tangential = mu == 0 ? "none" : tangential.value_or(default_tangential(normal));
  if (r.tangential != "none" && r.kt == 0)
    fail("--kt 0 with --mu {:g}: friction needs a tangential spring", mu);
  check(kp, kp >= 0 && kp <= 1e9, "--kp", "must be in [0, 1e9]");
  r.kp = kp;
  r.eta_p = eta_p.value_or(5 * r.eta_n);
  check(r.eta_p, r.eta_p >= 0 && r.eta_p <= 1e6, "--eta-p", "must be in [0, 1e6]");
  r.clip = clip;
  r.integrator = integrator;
  for (int c = 0; c < 3; ++c) check(gravity[c], std::abs(gravity[c]) <= 1e3, "--gravity", "components must be finite, |g| <= 1000");
  r.gravity = gravity;
  check(skin, skin > 0 && skin <= 2, "--skin", "must be in (0, 2] d");
  r.skin = skin;
  check(wake_tol, wake_tol >= 0 && wake_tol <= 1e-2, "--wake-tol", "must be in [0, 0.01] (0 computes every grain)");
  r.wake_tol = wake_tol;
  check(wake_margin, wake_margin >= 2.5 && wake_margin <= 1e3, "--wake-margin", "must be in [2.5, 1000] d");
  r.wake_margin = wake_margin;
  // What the law says of itself: e and t_c, its stiffest pair mode (UsageError for a
  // combination that is not compiled).
  const auto law = contact_model(r);
  r.linear = law->linear();
  r.dt_overlap = overlap_ref;
  const Collision col = law->collision(r.contact_speed);
  r.e = col.e;
  r.t_c = col.t_c;
  const PairMode mode = law->mode(r.dt_overlap);
  r.dt_max = stability_bound(integrator, mode.k, mode.c, r.kp, r.eta_p, has_wall, r.linear ? 1.2 : 0.6);
  // docs/MODEL.md's default 0.02 t_c, unless that is above the bound (strong dashpots, e.g. e = 0.1,
  // make the wall's overdamped mode the stiffest): then half the bound. For a law that is not
  // linear, t_c is that of its pair mode at dt_overlap (its stiffest), pi/omega.
  const double t_mode = r.linear ? r.t_c : contact_time(mode.k, mode.c);
  const bool study_default_stable = 0.02 * t_mode <= r.dt_max;
  r.dt = dt.value_or(study_default_stable ? 0.02 * t_mode : 0.5 * r.dt_max);
  const std::string t_name = r.linear ? "t_c" : "t_mode";
  r.dt_rule = dt ? "given" : (study_default_stable ? "0.02 " + t_name : "0.5 dt_max (0.02 " + t_name + " is above the bound)");
  check(r.dt, r.dt > 0, "--dt", "must be > 0");
  if (r.dt > r.dt_max) {
    if (r.linear)
      fail("--dt {:g} exceeds the stable limit {:.4g} for kn={:g}, eta_n={:.4g} with {} (t_c = {:.4g})",
           r.dt, r.dt_max, r.kn, r.eta_n, to_string(integrator), r.t_c);
    fail("--dt {:g} exceeds the stable limit {:.4g} for --normal {} with kn={:g}, eta_n={:.4g} at the overlap "
         "limit {:g} d, with {} (t_mode = {:.4g})",
         r.dt, r.dt_max, r.normal, r.kn, r.eta_n, r.dt_overlap, to_string(integrator), t_mode);
  }
  return r;
}

Parameters as_parameters(const DemParams::Resolved& r) {
  Parameters p;
  // The law's names where they are not those of a record from before the options (hooke, and
  // Cundall-Strack friction exactly when mu > 0): such a record reads back the same.
  const bool old_default = r.normal == "hooke" && r.tangential == (r.mu > 0 ? "cundall-strack" : "none");
  if (!old_default) {
    p.set("normal", r.normal);
    p.set("tangential", r.tangential);
  }
  if (!r.linear) {
    p.set("contact_speed", r.contact_speed);  // e and t_c are those of a collision at this speed
    p.set("dt_overlap", r.dt_overlap);        // dt_max: the pair mode at this overlap
  }
  p.set("kn", r.kn);
  p.set("eta_n", r.eta_n);
  p.set("kt", r.kt);
  p.set("eta_t", r.eta_t);
  p.set("mu", r.mu);
  p.set("kp", r.kp);
  p.set("eta_p", r.eta_p);
  p.set("dt", r.dt);
  p.set("dt_max", r.dt_max);
  p.set("dt_rule", r.dt_rule);
  p.set("integrator", to_string(r.integrator));
  p.set("e", r.e);
  p.set("t_c", r.t_c);
  p.set("clip", static_cast<std::int64_t>(r.clip));
  p.set("gravity", std::vector<double>{r.gravity[0], r.gravity[1], r.gravity[2]});
  p.set("skin", r.skin);
  p.set("wake_tol", r.wake_tol);
  p.set("wake_margin", r.wake_margin);
  p.set("mass", kMass);
  p.set("particle_diameter", kDiameter);
  p.set("moment_of_inertia", kInertia);
  return p;
}

}  // namespace gj::dem
