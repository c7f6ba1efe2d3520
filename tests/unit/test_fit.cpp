// The Levenberg-Marquardt fit and the psi0(X) interpolation (lib/theory/fit.hpp).
#include <catch2/catch.hpp>

#include <array>
#include <cmath>

#include "core/error.hpp"
#include "core/random.hpp"
#include "theory/fit.hpp"

using namespace gj::theory;

namespace {
double gauss(gj::Rng& rng) {  // Box-Muller, platform-independent
  const double u = 1 - rng.uniform(), v = rng.uniform();
  return std::sqrt(-2 * std::log(u)) * std::cos(2 * 3.14159265358979323846 * v);
}
// The paper's form (docs/MODEL.md), typed here so that the data do not come from the code under
// test: psi0 = sqrt(C0'^2 (1 - exp(-C1^2 X^2 / C0'^2))) + C2, C0' = C0 - C2.
double psi0_paper(double X, double C0, double C1, double C2) {
  const double c = C0 - C2;
  if (c == 0) return C2;
  return std::sqrt(c * c * (1 - std::exp(-C1 * C1 * X * X / (c * c)))) + C2;
}
const std::vector<double> kX = {0.4, 0.6, 0.8, 1.0, 1.3, 1.7, 2.2, 3.0, 4.0, 6.0};
constexpr double kC0 = 1.25, kC1 = 0.9, kC2 = 0.08, kSigma = 0.01;

FitResult noisy_fit(gj::Rng& rng, bool weighted) {
  std::vector<double> y, s;
  for (double x : kX) {
    y.push_back(psi0_paper(x, kC0, kC1, kC2) + kSigma * gauss(rng));
    s.push_back(weighted ? kSigma : 0.0);
  }
  return fit_psi0(kX, y, s);
}
}  // namespace

TEST_CASE("psi0 model has the asymptotes of docs/MODEL.md", "[fit]") {
  CHECK(psi0_model(0.0, kC0, kC1, kC2) == Approx(kC2));
  CHECK(psi0_model(1e3, kC0, kC1, kC2) == Approx(kC0));
  const double h = 1e-5;  // small X: psi0 ~ C1 X + C2
  CHECK((psi0_model(h, kC0, kC1, kC2) - kC2) / h == Approx(kC1).epsilon(1e-6));
  CHECK(psi0_model(2.0, kC0, -kC1, kC2) == psi0_model(2.0, kC0, kC1, kC2));
}

TEST_CASE("psi0_model is the paper's form", "[fit]") {
  for (const double x : {0.0, 0.1, 0.5, 1.0, 2.5, 7.0, 40.0})
    for (const auto& c : {std::array<double, 3>{kC0, kC1, kC2}, std::array<double, 3>{1.6, 0.4, -0.2},
                          std::array<double, 3>{0.5, 2.0, 0.5}}) {
      INFO("X = " << x << ", C = " << c[0] << " " << c[1] << " " << c[2]);
      CHECK(psi0_model(x, c[0], c[1], c[2]) == Approx(psi0_paper(x, c[0], c[1], c[2])).epsilon(1e-14));
    }
}

TEST_CASE("the fit recovers exact constants from noiseless data", "[fit]") {
  std::vector<double> y;
  for (double x : kX) y.push_back(psi0_paper(x, kC0, kC1, kC2));
  const auto r = fit_psi0(kX, y, std::vector<double>(kX.size(), kSigma));
  CHECK(r.weighted);
  CHECK(r.p(0) == Approx(kC0).epsilon(1e-7));
  CHECK(r.p(1) == Approx(kC1).epsilon(1e-7));
  CHECK(r.p(2) == Approx(kC2).margin(1e-7));
  CHECK(r.chi2 < 1e-10);
  CHECK(r.dof == 7);
}

TEST_CASE("the fit recovers known constants from noisy data with errors of the right size", "[fit]") {
  for (const bool weighted : {true, false}) {
    INFO((weighted ? "weighted" : "unweighted, covariance scaled by chi2/dof"));
    gj::Rng rng(gj::derive_seed(2024, weighted ? "test/fit/w" : "test/fit/u"));
    // One fit: the true constants within 3.5 sigma, the covariance symmetric and positive.
    const auto r = noisy_fit(rng, weighted);
    CHECK(r.weighted == weighted);
    const double truth[3] = {kC0, kC1, kC2};
    for (int k = 0; k < 3; ++k) {
      INFO("C" << k << " = " << r.p(k) << " +- " << r.err(k));
      CHECK(r.err(k) > 0);
      CHECK(std::abs(r.p(k) - truth[k]) < 3.5 * r.err(k));
    }
    CHECK((r.cov - r.cov.transpose()).norm() < 1e-12 * r.cov.norm());
    // Many fits: the pulls (p - truth)/err have unit spread, and chi2/dof averages 1.
    const int reps = 300;
    double pull2[3] = {0, 0, 0}, chi2 = 0;
    for (int i = 0; i < reps; ++i) {
      const auto q = noisy_fit(rng, weighted);
      for (int k = 0; k < 3; ++k) pull2[k] += std::pow((q.p(k) - truth[k]) / q.err(k), 2);
      chi2 += q.chi2 / q.dof;
    }
    for (int k = 0; k < 3; ++k) {
      const double spread = std::sqrt(pull2[k] / reps);
      INFO("C" << k << ": rms pull " << spread);
      CHECK(spread > 0.8);
      CHECK(spread < 1.3);
    }
    // chi2/dof of a weighted fit has mean 1 and spread sqrt(2/dof): the mean of `reps` fits
    // lies within 4 of its standard errors.
    if (weighted) CHECK(chi2 / reps == Approx(1.0).margin(4 * std::sqrt(2.0 / (kX.size() - 3) / reps)));
  }
}

TEST_CASE("the fit refuses too few points", "[fit]") {
  const std::vector<double> x = {1, 2, 3}, y = {0.5, 0.8, 0.9};
  CHECK_THROWS_AS(fit_psi0(x, y, {0.01, 0.01, 0.01}), gj::InputError);
  CHECK_THROWS_AS(fit_psi0({1, 2, 3, 4}, {0.5, 0.8, 0.9, 1.0}, {0, 0, 0, 0}), gj::InputError);
  CHECK_THROWS_AS(fit_psi0({1, -2, 3, 4}, {0.5, 0.8, 0.9, 1.0}, {}), gj::InputError);
}

TEST_CASE("the psi0 fit reports the branch C1 >= 0, C0 >= C2, its covariance carried over", "[fit]") {
  // The mirror branch (2 C2 - C0, -C1, C2) of kC0, kC1, kC2: the same curve, C0 below C2.
  FitResult r;
  r.p = Eigen::Vector3d(2 * kC2 - kC0, -kC1, kC2);
  Eigen::Matrix3d cov;
  cov << 4e-4, 1e-5, 2e-5,  //
      1e-5, 9e-4, -3e-5,    //
      2e-5, -3e-5, 1e-4;
  r.cov = cov;
  r.err = cov.diagonal().cwiseSqrt();
  for (double x : kX) REQUIRE(psi0_model(x, r.p(0), r.p(1), r.p(2)) == Approx(psi0_model(x, kC0, kC1, kC2)));
  canonical_psi0(r);
  CHECK(r.p(0) == Approx(kC0).epsilon(1e-12));
  CHECK(r.p(1) == Approx(kC1).epsilon(1e-12));
  CHECK(r.p(2) == Approx(kC2).epsilon(1e-12));
  // C0 -> 2 C2 - C0 and C1 -> -C1 by hand: var(2 C2 - C0) = 4 var C2 + var C0 - 4 cov(C0, C2), ...
  CHECK(r.cov(0, 0) == Approx(4 * cov(2, 2) + cov(0, 0) - 4 * cov(0, 2)));
  CHECK(r.cov(0, 2) == Approx(2 * cov(2, 2) - cov(0, 2)));
  CHECK(r.cov(0, 1) == Approx(-(2 * cov(2, 1) - cov(0, 1))));
  CHECK(r.cov(1, 2) == Approx(-cov(1, 2)));
  CHECK(r.err(0) == Approx(std::sqrt(r.cov(0, 0))));
  // A fit started on the mirror side ends on the reported branch.
  std::vector<double> y;
  for (double x : kX) y.push_back(psi0_paper(x, kC0, kC1, kC2));
  const FitResult f = fit_psi0(kX, y, std::vector<double>(kX.size(), kSigma));
  CHECK(f.p(0) >= f.p(2));
  CHECK(f.p(0) == Approx(kC0).epsilon(1e-6));
}
