#pragma once
// Weighted nonlinear least squares (Levenberg-Marquardt) and the scattering-angle interpolation
// psi0(X) of docs/MODEL.md ("Kinetic theory to compare with (fitkin)", last item).
#include <cstdint>
#include <functional>
#include <limits>
#include <vector>

#include <Eigen/Core>

namespace gj::theory {

// y = f(x; p) for one data point.
using Model = std::function<double(double x, const Eigen::VectorXd& p)>;

struct FitResult {
  Eigen::VectorXd p;    // best-fit parameters
  Eigen::VectorXd err;  // standard errors, sqrt(diag(cov))
  Eigen::MatrixXd cov;  // covariance of p
  double chi2 = 0;      // sum of squared weighted residuals at p
  int dof = 0;          // points - parameters
  int iterations = 0;
  // true: the sigmas were used as weights and the covariance is (J^T W J)^-1 (absolute errors);
  // false: no sigmas (or a zero one) were given, every point weighs the same, and the covariance
  // is scaled by the residual variance chi2/dof.
  bool weighted = false;
};

// The points a fit of `parameters` constants needs: one more than the constants (a degree of
// freedom), two more unweighted (the residual variance chi2/dof that scales the covariance
// needs its own). fitkin psi0 refuses fewer inputs with this count before it fits.
constexpr int fit_points_needed(int parameters, bool weighted) { return parameters + (weighted ? 1 : 2); }
// psi0(X) has 3 constants: as many distinct X, and fit_points_needed(kPsi0Constants, ...) points.
inline constexpr int kPsi0Constants = 3;

// Minimises sum_i ((y_i - f(x_i; p)) / sigma_i)^2 from p0 by Levenberg-Marquardt with a
// central-difference Jacobian. `sigma` empty, or any sigma_i <= 0, means unweighted (see
// FitResult::weighted). Throws InputError if there are no more points than parameters (fewer
// than parameters + 1 when unweighted: the scale needs a degree of freedom), if values are not
// finite, or if it does not converge.
FitResult levenberg_marquardt(const Model& f, const std::vector<double>& x,
                              const std::vector<double>& y, const std::vector<double>& sigma,
                              const Eigen::VectorXd& p0, int max_iterations = 500);

// psi0(X) = sqrt(C0'^2 (1 - exp(-C1^2 X^2 / C0'^2))) + C2,  C0' = C0 - C2
// (docs/MODEL.md: psi0 -> C0 for large X, psi0 ~ C1 X + C2 for small X). C0' = 0 gives C2.
double psi0_model(double X, double C0, double C1, double C2);

// The model depends on C1 and C0' only through C1^2 and C0'^2, so (C0, C1, C2) and
// (2 C2 - C0, -C1, C2) are the same curve. The reported branch has C1 >= 0 and C0' >= 0 (C0 >= C2:
// psi0 rises from C2 at X = 0 to C0 for large X), its covariance carried over.
void canonical_psi0(FitResult& r);

// Fits (C0, C1, C2) of psi0_model to points (X_i, psi0_i +- sem_i); the starting point is
// C0 = max psi0, C2 = 0, C1 = psi0 / X at the smallest X. The result is canonical_psi0's branch.
FitResult fit_psi0(const std::vector<double>& X, const std::vector<double>& psi0,
                   const std::vector<double>& sem);

// A bootstrap over seeds of fit_psi0: each of `draws` draws shifts every point i by the mean of
// its per-seed values per_seed[i] resampled with replacement, less their plain mean, and fits
// again with the same sems. err is the draws' standard deviation of (C0, C1, C2), lo and hi their
// 16 % and 84 % quantiles; `failed` counts draws whose fit did not converge. Seeded: the same
// inputs give the same result. Every point needs at least 2 seeds.
struct Psi0Bootstrap {
  Eigen::Vector3d err = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  Eigen::Vector3d lo = err, hi = err;
  std::int64_t failed = 0;
};
Psi0Bootstrap bootstrap_psi0(const std::vector<double>& X, const std::vector<double>& psi0,
                             const std::vector<double>& sem, const std::vector<std::vector<double>>& per_seed,
                             int draws, std::uint64_t seed);

}  // namespace gj::theory
