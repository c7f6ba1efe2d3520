#include "theory/fit.hpp"

#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include <Eigen/Dense>

#include "core/error.hpp"
#include "core/random.hpp"

namespace gj::theory {

namespace {

struct Problem {
  const Model& f;
  const std::vector<double>& x;
  const std::vector<double>& y;
  std::vector<double> w;  // 1 / sigma_i

  Eigen::VectorXd residuals(const Eigen::VectorXd& p) const {
    Eigen::VectorXd r(static_cast<Eigen::Index>(x.size()));
    for (std::size_t i = 0; i < x.size(); ++i)
      r(static_cast<Eigen::Index>(i)) = (y[i] - f(x[i], p)) * w[i];
    return r;
  }
  // d r / d p by central differences (r = weighted residuals, so J = -W df/dp).
  Eigen::MatrixXd jacobian(const Eigen::VectorXd& p) const {
    Eigen::MatrixXd J(static_cast<Eigen::Index>(x.size()), p.size());
    for (Eigen::Index k = 0; k < p.size(); ++k) {
      const double h = 1e-6 * std::max(1.0, std::abs(p(k)));
      Eigen::VectorXd a = p, b = p;
      a(k) += h;
      b(k) -= h;
      J.col(k) = (residuals(a) - residuals(b)) / (2 * h);
    }
    return J;
  }
};

}  // namespace

FitResult levenberg_marquardt(const Model& f, const std::vector<double>& x,
                              const std::vector<double>& y, const std::vector<double>& sigma,
                              const Eigen::VectorXd& p0, int max_iterations) {
  const auto n = static_cast<Eigen::Index>(x.size());
  const Eigen::Index np = p0.size();
  if (y.size() != x.size() || (!sigma.empty() && sigma.size() != x.size()))
    throw std::logic_error("levenberg_marquardt: x, y, sigma differ in length");
  bool weighted = !sigma.empty();
  for (std::size_t i = 0; i < x.size(); ++i) {
    if (!std::isfinite(x[i]) || !std::isfinite(y[i]))
      fail("fit: point {} is not finite (x = {:g}, y = {:g})", i, x[i], y[i]);
    if (weighted && !(sigma[i] > 0)) weighted = false;
  }
  const Eigen::Index need = fit_points_needed(static_cast<int>(np), weighted);
  if (n < need)
    fail("fit: {} points for {} parameters; need at least {}{}", n, np, need,
         weighted ? "" : " (unweighted: some standard error is 0, e.g. one seed per point)");

  Problem pr{f, x, y, std::vector<double>(x.size(), 1.0)};
  if (weighted)
    for (std::size_t i = 0; i < x.size(); ++i) pr.w[i] = 1 / sigma[i];

  FitResult out;
  out.weighted = weighted;
  Eigen::VectorXd p = p0;
  Eigen::VectorXd r = pr.residuals(p);
  if (!r.allFinite()) fail("fit: the model is not finite at the starting point");
  double chi2 = r.squaredNorm();
  double lambda = 1e-3;
  bool converged = false;
  int it = 0;
  for (; it < max_iterations && !converged; ++it) {
    const Eigen::MatrixXd J = pr.jacobian(p);
    const Eigen::MatrixXd A = J.transpose() * J;
    const Eigen::VectorXd g = J.transpose() * r;
    bool improved = false;
    while (lambda < 1e16) {
      Eigen::MatrixXd M = A;
      for (Eigen::Index k = 0; k < np; ++k) M(k, k) += lambda * std::max(A(k, k), 1e-12);
      const Eigen::VectorXd step = M.ldlt().solve(-g);
      const Eigen::VectorXd q = p + step;
      const Eigen::VectorXd rq = pr.residuals(q);
      const double c = rq.allFinite() ? rq.squaredNorm() : INFINITY;
      if (c <= chi2) {
        const bool small_step = step.norm() <= 1e-12 * (p.norm() + 1e-12);
        const bool small_gain = chi2 - c <= 1e-14 * std::max(chi2, 1e-300);
        p = q;
        r = rq;
        chi2 = c;
        lambda = std::max(lambda / 10, 1e-12);
        improved = true;
        converged = small_step || small_gain;
        break;
      }
      lambda *= 10;
    }
    if (!improved) converged = true;  // no step lowers chi2: at the minimum to precision
  }
  if (!converged) fail("fit: no convergence after {} iterations", max_iterations);

  const Eigen::MatrixXd J = pr.jacobian(p);
  const Eigen::MatrixXd A = J.transpose() * J;
  Eigen::FullPivLU<Eigen::MatrixXd> lu(A);
  if (!lu.isInvertible())
    fail("fit: the parameters are not determined by the data (singular normal matrix)");
  out.p = p;
  out.chi2 = chi2;
  out.dof = static_cast<int>(n - np);
  out.iterations = it;
  out.cov = lu.inverse();
  if (!weighted) out.cov *= chi2 / out.dof;
  out.err = out.cov.diagonal().cwiseMax(0).cwiseSqrt();
  return out;
}

double psi0_model(double X, double C0, double C1, double C2) {
  const double a = C0 - C2;  // C0'
  if (a == 0) return C2;
  return std::sqrt(a * a * (1 - std::exp(-C1 * C1 * X * X / (a * a)))) + C2;
}

FitResult fit_psi0(const std::vector<double>& X, const std::vector<double>& psi0,
                   const std::vector<double>& sem) {
  if (X.empty()) fail("fit: no points");
  for (double x : X)
    if (!(x > 0) || !std::isfinite(x)) fail("fit: X = {:g} is not a positive number", x);
  const auto lo = std::min_element(X.begin(), X.end()) - X.begin();
  Eigen::VectorXd p0(3);
  p0 << *std::max_element(psi0.begin(), psi0.end()), psi0[static_cast<std::size_t>(lo)] / X[static_cast<std::size_t>(lo)], 0.0;
  const Model m = [](double x, const Eigen::VectorXd& p) { return psi0_model(x, p(0), p(1), p(2)); };
  FitResult r = levenberg_marquardt(m, X, psi0, sem, p0);
  canonical_psi0(r);
  return r;
}

Psi0Bootstrap bootstrap_psi0(const std::vector<double>& X, const std::vector<double>& psi0,
                             const std::vector<double>& sem, const std::vector<std::vector<double>>& per_seed,
                             int draws, std::uint64_t seed) {
  if (per_seed.size() != psi0.size()) throw std::logic_error("bootstrap_psi0: one per-seed list per point");
  for (const auto& v : per_seed)
    if (v.size() < 2) throw std::logic_error("bootstrap_psi0: a point with fewer than 2 seeds");
  Rng rng(derive_seed(seed, "fitkin psi0 bootstrap"));
  std::vector<double> mean(per_seed.size());
  for (std::size_t i = 0; i < per_seed.size(); ++i)
    mean[i] = std::accumulate(per_seed[i].begin(), per_seed[i].end(), 0.0) / static_cast<double>(per_seed[i].size());
  Psi0Bootstrap out;
  std::vector<std::vector<double>> p(3);
  std::vector<double> y(psi0.size());
  for (int b = 0; b < draws; ++b) {
    for (std::size_t i = 0; i < per_seed.size(); ++i) {
      const auto& v = per_seed[i];
      double s = 0;
      for (std::size_t k = 0; k < v.size(); ++k) s += v[rng.below(v.size())];
      y[i] = psi0[i] + s / static_cast<double>(v.size()) - mean[i];
    }
    try {
      const FitResult d = fit_psi0(X, y, sem);
      for (std::size_t k = 0; k < 3; ++k) p[k].push_back(d.p(static_cast<Eigen::Index>(k)));
    } catch (const InputError&) {
      ++out.failed;
    }
  }
  for (std::size_t k = 0; k < 3 && p[0].size() >= 2; ++k) {
    auto& v = p[k];
    const double m = std::accumulate(v.begin(), v.end(), 0.0) / static_cast<double>(v.size());
    double ss = 0;
    for (double x : v) ss += (x - m) * (x - m);
    const auto e = static_cast<Eigen::Index>(k);
    out.err(e) = std::sqrt(ss / static_cast<double>(v.size() - 1));
    std::sort(v.begin(), v.end());
    const auto at = [&](double q) { return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1) + 0.5)]; };
    out.lo(e) = at(0.16);
    out.hi(e) = at(0.84);
  }
  return out;
}

void canonical_psi0(FitResult& r) {
  Eigen::Matrix3d T = Eigen::Matrix3d::Identity();  // new = T old, cov_new = T cov T^T
  if (r.p(1) < 0) T(1, 1) = -1;
  if (r.p(0) < r.p(2)) T.row(0) << -1, 0, 2;  // C0 -> 2 C2 - C0, i.e. C0' -> -C0'
  const Eigen::VectorXd p = r.p;
  const Eigen::MatrixXd cov = r.cov;
  const Eigen::MatrixXd Tx = T;
  r.p = Tx * p;
  r.cov = Tx * cov * Tx.transpose();
  r.err = r.cov.diagonal().cwiseMax(0).cwiseSqrt();
}

}  // namespace gj::theory
