// Kinetic-theory formulas (lib/theory/kinetic.hpp, docs/MODEL.md "Kinetic theory to compare with").
#include <catch2/catch.hpp>

#include <cmath>
#include <limits>

#include "theory/kinetic.hpp"

using namespace gj::theory;

namespace {
constexpr double kPi = 3.14159265358979323846;
bool rel(double got, double want, double tol = 1e-8) {
  return std::abs(got - want) <= tol * std::abs(want);
}
struct Row {
  double phi, chi, nu, zeta, gamma, eta_k, eta, Z;
};
}  // namespace

// Reference values: testdata/THEORY_VALUES.md (an independent Python evaluation of docs/MODEL.md's
// formulas), the tables "e = 0.75 (frictionless case)" and "e = 0.616 exactly", printed to 8
// decimals: the check allows half a unit of the last one, or 1e-8 relative where that is looser.
TEST_CASE("theory functions match THEORY_VALUES.md", "[theory]") {
  const Row e075[] = {
      {0.10, 1.30315501, 1.28306979, 0.23724698, 0.18591373, 0.95670025, 1.24279050, 1.45610425},
      {0.20, 1.75781250, 1.73071976, 0.32002004, 1.00310852, 0.83250085, 1.84411246, 2.23046875},
      {0.30, 2.47813411, 2.43993923, 0.45115879, 3.18187191, 0.74536676, 3.43027979, 3.60204082},
      {0.40, 3.70370370, 3.64661941, 0.67428090, 8.45418206, 0.69385433, 7.20546883, 6.18518519},
      {0.50, 6.09817168, 6.00418203, 1.11020779, 21.74978824, 0.67313223, 16.59641830, 11.67180044},
      {0.55, 9.48604483, 9.33983871, 1.72698989, 40.93793475, 0.65655184, 30.01493442, 19.26063631},
      {0.60, 21.34360088, 21.01463711, 3.88572725, 109.61893273, 0.63997145, 77.88513899, 45.82156184}};
  const Row e0616[] = {
      {0.10, 1.30315501, 1.25433982, 0.33819318, 0.17139194, 0.98727368, 1.25643669, 1.42117970},
      {0.20, 1.75781250, 1.69196619, 0.45618533, 0.92475536, 0.81476164, 1.73992402, 2.13625000},
      {0.30, 2.47813411, 2.38530511, 0.64312230, 2.93333478, 0.68202001, 3.09752364, 3.40279883},
      {0.40, 3.70370370, 3.56496581, 0.96118061, 7.79382293, 0.58749978, 6.38900793, 5.78814815},
      {0.50, 6.09817168, 5.86973885, 1.58258997, 20.05090464, 0.52601701, 14.63004425, 10.85464543},
      {0.55, 9.48604483, 9.13070488, 2.46180663, 37.74025829, 0.48860239, 26.42835961, 17.86239330},
      {0.60, 21.34360088, 20.54408597, 5.53906491, 101.05655940, 0.45118776, 68.55489972, 42.38951082}};
  // The tables carry 8 decimals: agreement to half a unit of the 8th decimal, and 1e-8
  // relative where that is looser.
  auto near = [](double got, double want) {
    return std::abs(got - want) <= std::max(0.5e-8, 1e-8 * std::abs(want));
  };
  for (const auto& [e, rows] : {std::pair{0.75, &e075}, std::pair{0.616, &e0616}}) {
    for (const Row& r : *rows) {
      INFO("e = " << e << ", phi = " << r.phi);
      CHECK(near(chi(r.phi), r.chi));
      CHECK(near(nu_eta_star(r.phi, e), r.nu));
      CHECK(near(zeta_star(r.phi, e), r.zeta));
      CHECK(near(gamma_star(r.phi, e), r.gamma));
      CHECK(near(eta_k_star(r.phi, e), r.eta_k));
      CHECK(near(eta_star(r.phi, e), r.eta));
      CHECK(near(pressure_ratio(r.phi, e), r.Z));
    }
  }
  // testdata/THEORY_VALUES.md, the c* line and "Extra check values".
  CHECK(near(c_star(0.75), -0.0137990513));
  CHECK(near(c_star(0.616), 0.0395529469));
  CHECK(c_star(1.0) == 0.0);
  CHECK(near(eta_star(0.3, 1.0), 4.11540608));
  CHECK(near(pressure_ratio(0.3, 1.0), 3.97376093));
  // "At e_bar = 0.6158407": the table's value is that of the unrounded e_bar(0.75, 0.2) =
  // 0.61584073464... (at the rounded 0.6158407 eta* differs by 3e-8 relative).
  CHECK(near(eta_star(0.5, e_bar(0.75, 0.2)), 14.6277779));
}

TEST_CASE("chi is continuous at phi_f and diverges at phi_c", "[theory]") {
  const double below = std::nextafter(kPhiFreeze, 0.0);
  CHECK(rel(chi(below), chi(kPhiFreeze), 1e-12));
  // Carnahan-Starling value at phi_f from its own formula.
  CHECK(rel(chi(kPhiFreeze), (1 - 0.49 / 2) / std::pow(1 - 0.49, 3), 1e-14));
  CHECK(chi(0.0) == 1.0);
  CHECK(chi(0.6399) > 1000);
  CHECK(std::isnan(chi(kPhiJam)));
  CHECK(std::isnan(chi(-0.1)));
  CHECK(std::isnan(eta_star(0.3, 1.5)));
}

TEST_CASE("e = 1: no cooling, no cumulant, Enskog's dense-gas viscosity", "[theory]") {
  CHECK(c_star(1.0) == 0.0);
  for (double phi : {0.0, 0.05, 0.2, 0.3, 0.45, 0.55, 0.62}) {
    INFO("phi = " << phi);
    CHECK(zeta_star(phi, 1.0) == 0.0);
    const double c = chi(phi);
    CHECK(rel(nu_eta_star(phi, 1.0), c, 1e-14));
    // Enskog (Chapman & Cowling, first Sonine approximation), eta / eta_0 with
    // eta_0 = (5/16) sqrt(m T / pi) / d^2:  (1/chi) [(1 + 8 phi chi / 5)^2 + 768 (phi chi)^2 / (25 pi)].
    const double enskog = ((1 + 8 * phi * c / 5) * (1 + 8 * phi * c / 5) +
                           768 * phi * phi * c * c / (25 * kPi)) / c;
    CHECK(rel(eta_star(phi, 1.0), enskog, 1e-12));
    CHECK(rel(pressure_ratio(phi, 1.0), 1 + 4 * phi * c, 1e-14));
  }
  // Dilute elastic limit: eta* -> 1 (the Chapman-Enskog dilute-gas viscosity).
  CHECK(rel(eta_star(0.0, 1.0), 1.0, 1e-14));
}

TEST_CASE("eta_kin and the effective restitution coefficient", "[theory]") {
  CHECK(rel(eta_scale(4.0), 5.0 / 16.0 * std::sqrt(4.0 / kPi), 1e-14));
  CHECK(rel(eta_kin(0.3, 0.75, 2.0), eta_scale(2.0) * eta_star(0.3, 0.75), 1e-14));
  // Against THEORY_VALUES.md's eta*(0.3, 0.75) = 3.43027979 and eta_0 = (5/(16 d^2)) sqrt(m T/pi).
  CHECK(rel(eta_kin(0.3, 0.75, 2.0), 5.0 / 16.0 * std::sqrt(2.0 / kPi) * 3.43027979, 2e-9));
  CHECK(rel(eta_kin(0.5, 0.616, 0.01, 2.0, 1.5), 5.0 / (16.0 * 2.25) * std::sqrt(0.02 / kPi) * 14.63004425, 2e-9));
  // The expansion typed from docs/MODEL.md, e - (pi/2) mu + (9/2) mu^2, at several points.
  for (const double e : {1.0, 0.75, 0.3})
    for (const double mu : {0.0, 0.05, 0.2, 0.4}) {
      INFO("e = " << e << ", mu = " << mu);
      CHECK(std::abs(e_bar(e, mu) - (e - 1.5707963267948966 * mu + 4.5 * mu * mu)) < 1e-15);
      CHECK(std::abs(effective_e(e, mu) - (mu == 0 ? e : e - 1.5707963267948966 * mu + 4.5 * mu * mu)) < 1e-15);
    }
  CHECK(rel(eta_kin(0.3, 0.75, 2.0, 4.0, 2.0), 5.0 / 64.0 * std::sqrt(8.0 / kPi) * eta_star(0.3, 0.75), 1e-14));
  // docs/MODEL.md and testdata/THEORY_VALUES.md: e_bar(0.75, 0.2) = 0.6158407.
  CHECK(std::abs(e_bar(0.75, 0.2) - 0.6158407) < 5e-8);
  CHECK(e_bar(0.8, 0.0) == 0.8);
  CHECK(effective_e(0.75, 0.0) == 0.75);
  CHECK(effective_e(0.75, 0.2) == e_bar(0.75, 0.2));
}

// --- The full Jenkins-Zhang (2002) effective restitution coefficient ---------------------------

namespace {
// Composite Simpson on [a, b] with n (even) intervals.
template <class F>
double simpson(F f, double a, double b, int n = 4000) {
  const double h = (b - a) / n;
  double s = f(a) + f(b);
  for (int i = 1; i < n; ++i) s += f(a + i * h) * (i % 2 ? 4 : 2);
  return s * h / 3;
}
// The collision averages that define a1, a2, b1, b2 (kinetic.cpp, docs/ANALYSIS.md), computed
// from the collision rule itself: m = 1, 2T/m = 1 (T = 1/2); normal contact speed u with weight
// u exp(-u^2/2), tangential g_t Gaussian of variance 1 + y per component (y = Theta/(K T));
// u = g cos t, |g_t| = sqrt(1 + y) g sin t, so that <F g^2> = 8 int F cos t sin t dt.
// Sliding (|g_t| > mu0 u): J_t = mu u; sticking: J_t = (mu/mu0)|g_t| (continuous at mu0).
struct Averages {
  double JG, J2;  // <J_t . g_t> (negative), <J_t^2>
};
Averages collision_averages(double mu, double mu0, double y) {
  const double w = std::sqrt(1 + y);
  const double t0 = std::atan(mu0 / w);  // stick-slip boundary in t
  const double k = mu / mu0;
  auto cs = [](double t) { return std::cos(t) * std::sin(t); };
  const double JG =
      8 * (simpson([&](double t) { return -k * w * w * std::pow(std::sin(t), 2) * cs(t); }, 0, t0) +
           simpson([&](double t) { return -mu * w * cs(t) * cs(t); }, t0, kPi / 2));
  const double J2 =
      8 * (simpson([&](double t) { return k * k * w * w * std::pow(std::sin(t), 2) * cs(t); }, 0, t0) +
           simpson([&](double t) { return mu * mu * std::pow(std::cos(t), 2) * cs(t); }, t0, kPi / 2));
  return {JG, J2};
}
}  // namespace

TEST_CASE("full Jenkins-Zhang e_bar: closed forms equal the collision averages", "[theory]") {
  // T = 1/2: b2 = -<J_t.g_t>/(4T), b1 = <J_t^2>/(4T), a1 = -(<J_t.g_t> + <J_t^2>)/T and
  // (2/5) a2 T = d/dy [<J_t.g_t>(y)/(1 + y)] at y = 0 (translational share of J_t.g_t).
  const double T = 0.5, h = 1e-5;
  for (const double e : {1.0, 0.75, 0.3})
    for (const double beta0 : {0.0, 0.58, -0.5, 1.0})
      for (const double mu : {0.01, 0.2, 0.5, 3.0}) {
        INFO("e = " << e << ", beta0 = " << beta0 << ", mu = " << mu);
        const JenkinsZhang jz = jenkins_zhang(e, mu, beta0);
        CHECK(rel(jz.mu0, 3.5 * (1 + e) * mu / (1 + beta0), 1e-14));
        const Averages a0 = collision_averages(mu, jz.mu0, 0);
        const Averages ap = collision_averages(mu, jz.mu0, h), am = collision_averages(mu, jz.mu0, -h);
        const double dshare = (ap.JG / (1 + h) - am.JG / (1 - h)) / (2 * h);
        CHECK(rel(jz.b2, -a0.JG / (4 * T), 1e-10));
        CHECK(rel(jz.b1, a0.J2 / (4 * T), 1e-10));
        CHECK(rel(jz.a1, -(a0.JG + a0.J2) / T, 1e-10));
        CHECK(rel(jz.a2, 2.5 * dshare / T, 1e-6));
        CHECK(rel(jz.e_bar, e - 0.5 * (jz.a1 - jz.a2 * jz.b1 / jz.b2), 1e-15));
        // e_bar from the averages of the test alone, not from the code's coefficients.
        const double a1 = -(a0.JG + a0.J2) / T, a2 = 2.5 * dshare / T;
        const double b1 = a0.J2 / (4 * T), b2 = -a0.JG / (4 * T);
        CHECK(std::abs(jz.e_bar - (e - 0.5 * (a1 - a2 * b1 / b2))) < 1e-6);
      }
}

TEST_CASE("full Jenkins-Zhang e_bar: values and limits", "[theory]") {
  // SedFoam's expression (solver/kineticTheoryModels/kineticTheoryModel/kineticTheoryModel.C at
  // 079bc886, beta0 = 0), transcribed as written there but without the 1e-4 it adds to mu0 as a
  // guard, evaluated in Python double precision: e = 0.75, mu = 0.2 -> 0.5670641062348785.
  CHECK(rel(e_bar_full(0.75, 0.2), 0.5670641062348785, 1e-13));
  CHECK(rel(e_bar_full(0.75, 0.2, 0.0), e_bar_full(0.75, 0.2), 0));
  // mu = 0 and beta0 = -1 (sticking contacts keep their tangential velocity): no friction at all.
  CHECK(e_bar_full(0.8, 0.0) == 0.8);
  CHECK(e_bar_full(0.8, 0.3, -1.0) == 0.8);
  CHECK(rel(e_bar_full(0.8, 0.3, -1 + 1e-9), 0.8, 1e-8));  // continuous there
  // mu -> infinity, all contacts stick: e - 2 r (1 - r), r = 2 (1 + beta0)/(7 (1 + e)).
  for (const double e : {1.0, 0.75})
    for (const double beta0 : {0.0, 0.5}) {
      const double r = 2 * (1 + beta0) / (7 * (1 + e));
      CHECK(std::abs(e_bar_full(e, 1e8, beta0) - (e - 2 * r * (1 - r))) < 1e-7);
      CHECK(std::abs(e_bar_full(e, 1e300, beta0) - (e - 2 * r * (1 - r))) < 1e-12);  // no overflow
    }
  CHECK(rel(e_bar_full(1.0, 1e9), 1 - 12.0 / 49, 1e-8));
  // Outside the domain: NaN.
  CHECK(std::isnan(e_bar_full(1.1, 0.2)));
  CHECK(std::isnan(e_bar_full(0.75, -0.1)));
  CHECK(std::isnan(e_bar_full(0.75, 0.2, 1.5)));
  CHECK(std::isnan(e_bar_full(0.75, std::numeric_limits<double>::infinity())));
}

TEST_CASE("full Jenkins-Zhang e_bar expands to e - (pi/2) mu + (9/2) mu^2", "[theory]") {
  // The error of the expansion has no mu^3 term: e_bar_full - e_bar = C4 mu^4 + C5 mu^5 + O(mu^6)
  // with C4 = -c^2 (9/2 - 2c/3), C5 = -10 c^3/pi, c = mu0/mu = 7 (1 + e)/(2 (1 + beta0)) (series
  // of the closed form, sympy). So err/mu^3 -> 0 linearly, halving mu divides err by 16, and
  // err/mu^4 -> C4.
  struct Case {
    double e, beta0;
  };
  for (const Case k : {Case{0.75, 0.0}, Case{1.0, 0.5}, Case{0.3, 0.9}, Case{1.0, -0.5}}) {
    const double c = 3.5 * (1 + k.e) / (1 + k.beta0);
    const double C4 = -c * c * (4.5 - 2 * c / 3), C5 = -10 * c * c * c / kPi;
    INFO("e = " << k.e << ", beta0 = " << k.beta0 << ", c = " << c << ", C4 = " << C4);
    auto err = [&](double mu) {
      const JenkinsZhang jz = jenkins_zhang(k.e, mu, k.beta0);
      // e_bar_full - e_bar without the cancellation of e: both are e minus a loss.
      return (kPi / 2 * mu - 4.5 * mu * mu) - 0.5 * (jz.a1 - jz.a2 * jz.b1 / jz.b2);
    };
    double mu = 0.04 / c;  // c mu = 0.04, then halved
    double prev = err(mu);
    for (int i = 0; i < 4; ++i) {
      mu /= 2;
      const double cur = err(mu);
      INFO("mu = " << mu << ", err = " << cur << ", err/mu^3 = " << cur / std::pow(mu, 3));
      CHECK(std::abs(cur) < std::abs(prev) / 14);           // O(mu^4): ratio -> 16
      CHECK(std::abs(cur) < 0.05 * std::abs(C4) * std::pow(mu, 3));  // so certainly o(mu^3)
      prev = cur;
    }
    CHECK(rel(prev / std::pow(mu, 4), C4 + C5 * mu, 1e-3));  // c mu = 0.0025
    CHECK(e_bar_full(k.e, 1e-12, k.beta0) == Approx(e_bar(k.e, 1e-12)).epsilon(1e-15));
  }
}
