#include "analysis/scatter.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <set>

#include "analysis/trajectory.hpp"
#include "core/error.hpp"
#include "core/random.hpp"
#include "io/tsv.hpp"

namespace gj::analysis {

namespace {
constexpr double kPi = 3.14159265358979323846;

// Sample standard deviation over sqrt(count): the standard error of a mean over seeds.
double sem(const std::vector<double>& v) {
  const auto s = static_cast<double>(v.size());
  if (v.size() < 2) return 0;
  double mean = 0;
  for (double x : v) mean += x;
  mean /= s;
  double var = 0;
  for (double x : v) var += (x - mean) * (x - mean);
  var /= (s - 1);
  return std::sqrt(var / s);
}

void histogram(const std::vector<double>& x, double lo, double hi, int bins,
               std::vector<double>& edges, std::vector<std::int64_t>& counts,
               std::vector<double>& density) {
  const double w = (hi - lo) / bins;
  edges.resize(static_cast<std::size_t>(bins) + 1);
  for (int i = 0; i <= bins; ++i) edges[static_cast<std::size_t>(i)] = lo + i * w;
  counts.assign(static_cast<std::size_t>(bins), 0);
  for (double v : x) {
    if (!std::isfinite(v)) continue;
    const int k = std::clamp(static_cast<int>(std::floor((v - lo) / w)), 0, bins - 1);
    ++counts[static_cast<std::size_t>(k)];
  }
  density.resize(counts.size());
  const double n = static_cast<double>(x.size());
  for (std::size_t k = 0; k < counts.size(); ++k)
    density[k] = n > 0 ? static_cast<double>(counts[k]) / (n * w) : 0.0;
}

// atan2(<u_r>, <u_z>) of the given grains (u_z = -v_z) and its delta-method error.
struct MeanDirection {
  double value = std::numeric_limits<double>::quiet_NaN(), sem_grains = 0;
};
MeanDirection mean_direction(const std::vector<double>& ur, const std::vector<double>& uz) {
  MeanDirection m;
  const double n = static_cast<double>(ur.size());
  if (ur.empty()) return m;
  double sr = 0, sz = 0;
  for (std::size_t i = 0; i < ur.size(); ++i) {
    sr += ur[i];
    sz += uz[i];
  }
  const double mr = sr / n, mz = sz / n;
  m.value = std::atan2(mr, mz);
  if (ur.size() < 2) return m;
  double vrr = 0, vzz = 0, vrz = 0;
  for (std::size_t i = 0; i < ur.size(); ++i) {
    vrr += (ur[i] - mr) * (ur[i] - mr);
    vzz += (uz[i] - mz) * (uz[i] - mz);
    vrz += (ur[i] - mr) * (uz[i] - mz);
  }
  const double k = 1.0 / ((n - 1) * n);  // variance of a mean
  const double q = mr * mr + mz * mz;
  if (q > 0) {
    const double a = mz / q, b = -mr / q;
    m.sem_grains = std::sqrt(std::max(0.0, k * (a * a * vrr + b * b * vzz + 2 * a * b * vrz)));
  }
  return m;
}

// Standard deviation of `estimate` over bootstrap resamples of x (fixed stream, reproducible).
template <class F>
double bootstrap_sem(const std::vector<double>& x, const std::string& stream, F estimate) {
  if (x.size() < 2) return 0;
  gj::Rng rng(gj::derive_seed(20120419, "scatter/bootstrap/" + stream));
  std::vector<double> draw(x.size()), values;
  values.reserve(kGrainBootstrap);
  for (int b = 0; b < kGrainBootstrap; ++b) {
    for (auto& d : draw) d = x[rng.below(x.size())];
    values.push_back(estimate(draw));
  }
  double mean = 0;
  for (double v : values) mean += v;
  mean /= static_cast<double>(values.size());
  double var = 0;
  for (double v : values) var += (v - mean) * (v - mean);
  return std::sqrt(var / static_cast<double>(values.size() - 1));
}
}  // namespace

const std::vector<std::string> kScatterSelections = {"all", "deflected"};
const std::vector<std::string> kScatterEstimators = {"mean", "peak", "peak_omega", "median"};

double psi_peak(const std::vector<double>& psi, int bins, bool omega, double lo) {
  if (bins < 1) throw std::logic_error("psi_peak: bins < 1");
  std::vector<double> x;
  for (double p : psi)
    if (std::isfinite(p)) x.push_back(std::clamp(p, 0.0, kPi));
  if (x.empty()) return std::numeric_limits<double>::quiet_NaN();
  const int m = std::max(bins, std::min(kPeakSubdivisions * bins, kPeakMaxNodes));
  const double dx = kPi / m;  // nodes at (j + 1/2) dx
  // Reflection at the ends of [0, pi] (repeated for a kernel wider than the range).
  auto reflect = [m](long j) {
    for (;;) {
      if (j < 0) j = -1 - j;
      else if (j >= m) j = 2L * m - 1 - j;
      else return static_cast<std::size_t>(j);
    }
  };
  // Linear binning keeps the position of a grain within a node spacing.
  std::vector<double> h(static_cast<std::size_t>(m), 0.0);
  for (double p : x) {
    const double u = p / dx - 0.5;
    const double j0 = std::floor(u), f = u - j0;
    h[reflect(static_cast<long>(j0))] += 1 - f;
    h[reflect(static_cast<long>(j0) + 1)] += f;
  }
  const double sigma = kPi / bins;
  const long half = static_cast<long>(std::ceil(4 * sigma / dx));
  std::vector<double> w(static_cast<std::size_t>(2 * half + 1));
  for (long k = -half; k <= half; ++k) {
    const double z = k * dx / sigma;
    w[static_cast<std::size_t>(k + half)] = std::exp(-0.5 * z * z);
  }
  std::vector<double> s(static_cast<std::size_t>(m), 0.0);
  for (long j = 0; j < m; ++j) {
    const double hj = h[static_cast<std::size_t>(j)];
    if (hj == 0) continue;
    for (long k = -half; k <= half; ++k) s[reflect(j + k)] += hj * w[static_cast<std::size_t>(k + half)];
  }
  if (omega)
    for (long j = 0; j < m; ++j) s[static_cast<std::size_t>(j)] /= std::sin((j + 0.5) * dx);
  const long first = std::clamp(static_cast<long>(std::ceil(lo / dx - 0.5)), 0L, static_cast<long>(m) - 1);
  const auto best = static_cast<long>(std::max_element(s.begin() + first, s.end()) - s.begin());
  const double y0 = s[reflect(best - 1)], y1 = s[static_cast<std::size_t>(best)], y2 = s[reflect(best + 1)];
  const double curv = y0 - 2 * y1 + y2;
  const double shift = curv < 0 ? std::clamp(0.5 * (y0 - y2) / curv, -0.5, 0.5) : 0.0;
  return std::clamp((best + 0.5 + shift) * dx, std::clamp(lo, 0.0, kPi), kPi);
}

double psi_median(std::vector<double> psi) {
  psi.erase(std::remove_if(psi.begin(), psi.end(), [](double p) { return !std::isfinite(p); }), psi.end());
  if (psi.empty()) return std::numeric_limits<double>::quiet_NaN();
  const std::size_t n = psi.size(), k = n / 2;
  std::nth_element(psi.begin(), psi.begin() + static_cast<std::ptrdiff_t>(k), psi.end());
  const double hi = psi[k];
  if (n % 2) return hi;
  const double lo = *std::max_element(psi.begin(), psi.begin() + static_cast<std::ptrdiff_t>(k));
  return 0.5 * (lo + hi);
}

const Psi0Candidate& ScatterResult::candidate(const std::string& name) const {
  for (const auto& c : candidates)
    if (c.name == name) return c;
  throw std::logic_error("ScatterResult: no candidate " + name);
}

double radial_velocity(const Eigen::Vector3d& position, const Eigen::Vector3d& velocity) {
  const Eigen::Vector2d rp = position.head<2>();
  const Eigen::Vector2d vp = velocity.head<2>();
  const double r = rp.norm();
  if (r == 0) return vp.norm();
  return vp.dot(rp) / r;
}

double scattering_angle(const Eigen::Vector3d& velocity) {
  const double s = velocity.norm();
  if (s == 0) return std::numeric_limits<double>::quiet_NaN();
  return std::acos(std::clamp(-velocity.z() / s, -1.0, 1.0));
}

double velocity_azimuth(const Eigen::Vector3d& velocity) {
  return std::atan2(velocity.x(), velocity.y());
}

namespace {
// The candidate definitions of psi0 and the kept fraction; psi0* become the chosen candidate's.
void add_candidates(ScatterResult& r, const std::vector<ScatterSample>& seeds, int bins,
                    const ScatterChoice& choice) {
  const std::size_t S = seeds.size();
  // Per selection (0: all, 1: deflected), per seed: u_r, u_z and psi of the kept grains.
  struct Kept {
    std::vector<double> ur, uz, psi;
  };
  std::vector<std::array<Kept, 2>> per(S);
  std::array<Kept, 2> pooled;
  std::size_t offset = 0;
  for (std::size_t s = 0; s < S; ++s) {
    const auto& smp = seeds[s];
    for (Eigen::Index i = 0; i < smp.velocity.cols(); ++i) {
      const Eigen::Vector3d v = smp.velocity.col(i);
      const double psi = r.psi[offset + static_cast<std::size_t>(i)];
      const double ur = radial_velocity(smp.position.col(i), v), uz = -v.z();
      for (int sel = 0; sel < 2; ++sel) {
        if (sel == 1 && !(psi > choice.min_psi)) continue;
        for (Kept* k : {&per[s][static_cast<std::size_t>(sel)], &pooled[static_cast<std::size_t>(sel)]}) {
          k->ur.push_back(ur);
          k->uz.push_back(uz);
          k->psi.push_back(psi);
        }
      }
    }
    offset += static_cast<std::size_t>(smp.velocity.cols());
    r.kept_counts.push_back(static_cast<std::int64_t>(per[s][1].psi.size()));
    r.kept_fraction_seed.push_back(static_cast<double>(per[s][1].psi.size()) /
                                   static_cast<double>(per[s][0].psi.size()));
  }
  const double n_all = static_cast<double>(pooled[0].psi.size());
  r.kept_fraction = static_cast<double>(pooled[1].psi.size()) / n_all;
  r.kept_fraction_sem = sem(r.kept_fraction_seed);
  r.kept_fraction_sem_grains = n_all > 1 ? std::sqrt(r.kept_fraction * (1 - r.kept_fraction) / n_all) : 0.0;
  for (const auto& est : kScatterEstimators) {
    for (int sel = 0; sel < 2; ++sel) {
      Psi0Candidate c;
      c.name = "psi0_" + est + "_" + kScatterSelections[static_cast<std::size_t>(sel)];
      const Kept& all = pooled[static_cast<std::size_t>(sel)];
      const double lo = sel == 1 ? choice.min_psi : 0.0;
      auto value_of = [&](const Kept& k) {
        if (est == "mean") return mean_direction(k.ur, k.uz).value;
        if (est == "median") return psi_median(k.psi);
        return psi_peak(k.psi, bins, est == "peak_omega", lo);
      };
      for (std::size_t s = 0; s < S; ++s) c.seed.push_back(value_of(per[s][static_cast<std::size_t>(sel)]));
      c.value = value_of(all);
      c.sem = sem(c.seed);
      if (all.psi.empty()) {
        c.sem_grains = std::numeric_limits<double>::quiet_NaN();
      } else if (est == "mean") {
        c.sem_grains = mean_direction(all.ur, all.uz).sem_grains;
      } else if (est == "median") {
        c.sem_grains = bootstrap_sem(all.psi, est, [](const std::vector<double>& x) { return psi_median(x); });
      } else {
        const bool omega = est == "peak_omega";
        c.sem_grains = bootstrap_sem(all.psi, est,
                                     [&](const std::vector<double>& x) { return psi_peak(x, bins, omega, lo); });
      }
      r.candidates.push_back(std::move(c));
    }
  }
  // psi0_mean_all is psi0 as computed above (the same sums), so the default stays bit for bit.
  for (auto& c : r.candidates)
    if (c.name == "psi0_mean_all") {
      c.value = r.psi0;
      c.sem = r.psi0_sem;
      c.sem_grains = r.psi0_sem_grains;
      c.seed = r.psi0_seed;
    }
  r.chosen = choice.candidate();
  const Psi0Candidate& chosen = r.candidate(r.chosen);
  r.psi0 = chosen.value;
  r.psi0_sem = chosen.sem;
  r.psi0_sem_grains = chosen.sem_grains;
  r.psi0_seed = chosen.seed;
}
}  // namespace

ScatterResult analyse_scatter(const std::vector<ScatterSample>& seeds, int bins,
                              const ScatterChoice& choice) {
  if (seeds.empty()) throw std::logic_error("analyse_scatter: no seeds");
  if (bins < 1) throw std::logic_error("analyse_scatter: bins < 1");
  ScatterResult r;
  // Pooled sums over all grains.
  double n_all = 0, svr = 0, svz = 0, svr2 = 0, svz2 = 0, svrvz = 0, spsi = 0, spsi2 = 0;
  std::array<double, kHarmonics> sc{}, sc2{};
  for (const auto& s : seeds) {
    const Eigen::Index n = s.velocity.cols();
    if (n == 0 || s.position.cols() != n) throw std::logic_error("analyse_scatter: bad sample");
    double vr = 0, vz = 0, ps = 0;
    std::array<double, kHarmonics> c{};
    for (Eigen::Index i = 0; i < n; ++i) {
      const Eigen::Vector3d v = s.velocity.col(i);
      const double ur = radial_velocity(s.position.col(i), v);
      const double uz = -v.z();
      const double psi = scattering_angle(v);
      const double phi = velocity_azimuth(v);
      r.psi.push_back(psi);
      r.phi.push_back(phi);
      vr += ur;
      vz += uz;
      svr2 += ur * ur;
      svz2 += uz * uz;
      svrvz += ur * uz;
      const double p = std::isfinite(psi) ? psi : 0.0;
      ps += p;
      spsi2 += p * p;
      for (int k = 0; k < kHarmonics; ++k) {
        const double ck = std::cos(k * phi);
        c[static_cast<std::size_t>(k)] += ck;
        sc2[static_cast<std::size_t>(k)] += ck * ck;
      }
    }
    const double dn = static_cast<double>(n);
    r.counts.push_back(n);
    r.psi0_seed.push_back(std::atan2(vr / dn, vz / dn));
    r.psi_mean_seed.push_back(ps / dn);
    std::array<double, kHarmonics> vn{};
    for (int k = 0; k < kHarmonics; ++k) {
      vn[static_cast<std::size_t>(k)] = c[static_cast<std::size_t>(k)] / dn;
      sc[static_cast<std::size_t>(k)] += c[static_cast<std::size_t>(k)];
    }
    r.v_n_seed.push_back(vn);
    n_all += dn;
    svr += vr;
    svz += vz;
    spsi += ps;
  }
  // Pooled values.
  const double mr = svr / n_all, mz = svz / n_all;
  r.psi0 = std::atan2(mr, mz);
  r.psi_mean = spsi / n_all;
  for (int k = 0; k < kHarmonics; ++k) r.v_n[static_cast<std::size_t>(k)] = sc[static_cast<std::size_t>(k)] / n_all;
  // Errors over seeds.
  r.psi0_sem = sem(r.psi0_seed);
  r.psi_mean_sem = sem(r.psi_mean_seed);
  for (int k = 0; k < kHarmonics; ++k) {
    std::vector<double> col;
    for (const auto& v : r.v_n_seed) col.push_back(v[static_cast<std::size_t>(k)]);
    r.v_n_sem[static_cast<std::size_t>(k)] = sem(col);
  }
  // Grain-level errors of the pooled values (independent grains).
  auto var_of_mean = [n_all](double s1, double s2) {
    if (n_all < 2) return 0.0;
    const double m = s1 / n_all;
    return std::max(0.0, (s2 / n_all - m * m) * n_all / (n_all - 1)) / n_all;
  };
  {
    const double var_r = var_of_mean(svr, svr2), var_z = var_of_mean(svz, svz2);
    const double cov_rz = n_all < 2 ? 0.0 : (svrvz / n_all - mr * mz) / (n_all - 1);
    const double q = mr * mr + mz * mz;
    if (q > 0) {  // psi0 = atan2(A, B): d/dA = B/q, d/dB = -A/q
      const double a = mz / q, b = -mr / q;
      r.psi0_sem_grains = std::sqrt(std::max(0.0, a * a * var_r + b * b * var_z + 2 * a * b * cov_rz));
    }
  }
  r.psi_mean_sem_grains = std::sqrt(var_of_mean(spsi, spsi2));
  for (int k = 0; k < kHarmonics; ++k)
    r.v_n_sem_grains[static_cast<std::size_t>(k)] =
        std::sqrt(var_of_mean(sc[static_cast<std::size_t>(k)], sc2[static_cast<std::size_t>(k)]));
  histogram(r.psi, 0, kPi, bins, r.psi_edges, r.psi_hist, r.psi_pdf);
  histogram(r.phi, -kPi, kPi, bins, r.phi_edges, r.phi_hist, r.dN_dphi);
  add_candidates(r, seeds, bins, choice);
  return r;
}

void ScatterSpec::validate() const {
  if (inputs.empty()) throw UsageError("give at least one trajectory");
  if (bins < 1 || bins > 100000) fail("--bins {} is out of range: must be in [1, 100000]", bins);
  if (tmin && !std::isfinite(*tmin)) fail("--tmin {:g} is not a finite number", *tmin);
  if (tmax && !std::isfinite(*tmax)) fail("--tmax {:g} is not a finite number", *tmax);
  auto member = [](const std::vector<std::string>& set, const std::string& x) {
    return std::find(set.begin(), set.end(), x) != set.end();
  };
  if (!member(kScatterSelections, choice.select))
    fail("--select {} is not one of: all, deflected", choice.select);
  if (!member(kScatterEstimators, choice.estimator))
    fail("--estimator {} is not one of: mean, peak, peak_omega, median", choice.estimator);
  if (!(choice.min_psi >= 0 && choice.min_psi < kPi))
    fail("--min-psi {:g} is out of range: must be in [0, pi)", choice.min_psi);
  if (tmin && tmax && !(*tmin < *tmax))
    fail("--tmin {:g} --tmax {:g} is an empty window (need tmin < tmax)", *tmin, *tmax);
  if (direction != "velocity" && direction != "position")
    fail("--direction {} is not one of: velocity, position", direction);
  std::set<std::string> seen;
  for (const auto& f : inputs) {
    std::error_code ec;
    const auto canon = std::filesystem::weakly_canonical(f, ec).string();
    if (!seen.insert(ec ? f : canon).second) fail("{}: given twice (each seed once)", f);
  }
}

const std::vector<std::string> kPerRunKeys = {
    "seed",   "command_line", "version", "threads", "jet",        "wall",
    "output", "config",       "checkpoint", "resume", "wall_time", "elapsed",
    "resumed_from", "resumed_at_step",
    // a lattice turned at random per seed (jetgen --orientation random) holds its own count
    "lattice_angle", "lattice_offset", "count", "sites", "vacancies", "fill_realised", "phi0"};

namespace {
bool same_value(const ParamValue& a, const ParamValue& b) {
  auto close = [](double x, double y) {
    return x == y || std::abs(x - y) <= 1e-12 * std::max(std::abs(x), std::abs(y));
  };
  const auto* ia = std::get_if<std::int64_t>(&a);
  const auto* ib = std::get_if<std::int64_t>(&b);
  const auto* da = std::get_if<double>(&a);
  const auto* db = std::get_if<double>(&b);
  if ((ia || da) && (ib || db)) {
    if (ia && ib) return *ia == *ib;
    return close(ia ? static_cast<double>(*ia) : *da, ib ? static_cast<double>(*ib) : *db);
  }
  if (a.index() != b.index()) return false;
  if (const auto* va = std::get_if<std::vector<double>>(&a)) {
    const auto& vb = std::get<std::vector<double>>(b);
    if (va->size() != vb.size()) return false;
    for (std::size_t i = 0; i < va->size(); ++i)
      if (!close((*va)[i], vb[i])) return false;
    return true;
  }
  return a == b;
}

std::string show(const ParamValue* v) {
  if (!v) return "absent";
  return std::visit(
      [](const auto& x) -> std::string {
        using T = std::decay_t<decltype(x)>;
        if constexpr (std::is_same_v<T, std::vector<double>>) {
          std::string s = "[";
          for (std::size_t i = 0; i < x.size(); ++i) {
            if (i) s += ", ";
            s += fmt::format("{:g}", x[i]);
          }
          return s + "]";
        } else if constexpr (std::is_same_v<T, std::string>) {
          return "'" + x + "'";
        } else {
          return fmt::format("{}", x);
        }
      },
      *v);
}
}  // namespace

void check_same_scene(const io::InputFile& a, const io::InputFile& b) {
  for (const std::string tool : {"jetgen", "wallgen", "demrun"}) {
    const auto pa = a.maybe_parameters(tool), pb = b.maybe_parameters(tool);
    if (!pa && !pb) continue;
    if (!pa || !pb)
      fail("{} and {} are not the same scene: only {} has /parameters/{}", a.path(), b.path(),
           pa ? a.path() : b.path(), tool);
    auto per_run = [](const std::string& k) {
      return std::find(kPerRunKeys.begin(), kPerRunKeys.end(), k) != kPerRunKeys.end();
    };
    for (const auto* p : {&*pa, &*pb})
      for (const auto& [key, value] : p->entries()) {
        if (per_run(key)) continue;
        const ParamValue* va = pa->find(key);
        const ParamValue* vb = pb->find(key);
        if (!va || !vb || !same_value(*va, *vb))
          fail("{} and {} are not the same scene: /parameters/{} {} = {} vs {} (pool only seeds of "
               "one scene)",
               a.path(), b.path(), tool, key, show(va), show(vb));
      }
  }
}

SceneGeometry scene_geometry(const io::InputFile& in) {
  const Parameters jet = in.parameters("jetgen");
  const Parameters wall = in.parameters("wallgen");
  const std::string wj = in.path() + ": /parameters/jetgen";
  SceneGeometry g;
  g.D_tar = wall.real("diameter", in.path() + ": /parameters/wallgen");
  if (jet.has("diameter")) {
    g.D_jet = jet.real("diameter", wj);
  } else if (jet.has("equivalent_diameter")) {
    g.D_jet = jet.real("equivalent_diameter", wj);
  } else {
    g.D_jet = 2 * std::sqrt(jet.real("area", wj) / kPi);
  }
  if (!(g.D_jet > 0) || !(g.D_tar > 0))
    fail("{}: jet diameter {:g} and target diameter {:g} must be > 0", in.path(), g.D_jet, g.D_tar);
  g.X = g.D_tar / g.D_jet;
  g.D_tar_built = g.X_built = NAN;
  if (in.has("particles/wall/anchor")) {
    const auto dims = in.dims("particles/wall/anchor");
    if (dims.size() == 2 && dims[1] == 3 && dims[0] > 0) {
      const auto a = in.reals("particles/wall/anchor", {dims[0], 3});
      double outer = 0;
      for (std::size_t k = 0; k < dims[0]; ++k) outer = std::max(outer, std::hypot(a[3 * k], a[3 * k + 1]));
      g.D_tar_built = 2 * (outer + 0.5);  // wall particles have diameter d
      g.X_built = g.D_tar_built / g.D_jet;
    }
  }
  if (jet.has("eccentricity")) {
    g.eps = jet.real("eccentricity", wj);
  } else if (jet.has("aspect")) {
    const double l = jet.real("aspect", wj);
    g.eps = (l * l - 1) / (l * l + 1);
  }
  return g;
}

namespace {
// One seed's /scattered rows inside the window.
ScatterSample read_scattered(const io::InputFile& in, const ScatterSpec& spec) {
  if (!in.has("scattered"))
    fail("{}: no /scattered group (not a demrun trajectory with scattering records)", in.path());
  const auto k = in.dims("scattered/time");
  if (k.size() != 1) fail("{}: /scattered/time is not one-dimensional", in.path());
  const h5::Size n = k[0];
  const auto id = in.integers("scattered/id", {n});
  const auto t = in.reals("scattered/time", {n});
  const auto x = in.reals("scattered/position", {n, 3});
  const auto v = in.reals("scattered/velocity", {n, 3});
  if (n == 0) fail("{}: /scattered is empty (no grain scattered in this run)", in.path());
  std::set<std::int64_t> ids;
  for (auto i : id) {
    if (i < 0) fail("{}: /scattered/id has a negative id {}", in.path(), i);
    if (!ids.insert(i).second) fail("{}: /scattered/id lists grain {} twice", in.path(), i);
  }
  const double lo = spec.tmin.value_or(-INFINITY), hi = spec.tmax.value_or(INFINITY);
  std::vector<std::size_t> keep;
  for (std::size_t i = 0; i < n; ++i)
    if (t[i] >= lo && t[i] <= hi) keep.push_back(i);
  if (keep.empty()) {
    const auto [mn, mx] = std::minmax_element(t.begin(), t.end());
    fail("{}: no grain scattered in the window [{:g}, {:g}] (scattering times span [{:g}, {:g}])",
         in.path(), lo, hi, *mn, *mx);
  }
  ScatterSample s;
  s.position.resize(3, static_cast<Eigen::Index>(keep.size()));
  s.velocity.resize(3, static_cast<Eigen::Index>(keep.size()));
  for (std::size_t j = 0; j < keep.size(); ++j)
    for (int c = 0; c < 3; ++c) {
      s.position(c, static_cast<Eigen::Index>(j)) = x[3 * keep[j] + static_cast<std::size_t>(c)];
      s.velocity(c, static_cast<Eigen::Index>(j)) = v[3 * keep[j] + static_cast<std::size_t>(c)];
    }
  for (Eigen::Index j = 0; j < s.velocity.cols(); ++j)
    if (s.velocity.col(j).squaredNorm() == 0)
      fail("{}: /scattered/velocity of grain {} is zero (a scattered grain must move)", in.path(),
           id[keep[static_cast<std::size_t>(j)]]);
  if (spec.direction == "position")
    for (Eigen::Index j = 0; j < s.position.cols(); ++j) {
      const double norm = s.position.col(j).norm();
      if (!(norm > 0))
        fail("{}: /scattered/position of grain {} is the target's centre (--direction position "
             "needs a direction)", in.path(), id[keep[static_cast<std::size_t>(j)]]);
      s.velocity.col(j) = s.position.col(j) / norm;
    }
  return s;
}

void put(h5::Id g, const std::string& name, const std::vector<double>& v) {
  h5::write_dataset(g, name, v.data(), {v.size()});
}
void put(h5::Id g, const std::string& name, const std::vector<std::int64_t>& v) {
  h5::write_dataset(g, name, v.data(), {v.size()}, {h5::Storage::i64, true});
}
void put(h5::Id g, const std::string& name, double x) { h5::write_dataset(g, name, &x, {}); }
template <std::size_t N>
void put(h5::Id g, const std::string& name, const std::array<double, N>& a) {
  h5::write_dataset(g, name, a.data(), {N});
}
}  // namespace

void run_scatter(const ScatterSpec& spec, const std::string& output, const io::Provenance& prov) {
  spec.validate();
  std::vector<io::InputFile> files;
  files.reserve(spec.inputs.size());
  for (const auto& p : spec.inputs) files.emplace_back(p);
  std::vector<ScatterSample> samples;
  for (const auto& f : files) samples.push_back(read_scattered(f, spec));
  for (std::size_t i = 1; i < files.size(); ++i) check_same_scene(files[0], files[i]);
  const SceneGeometry geo = scene_geometry(files[0]);
  std::vector<double> seeds;
  for (const auto& f : files) {
    const auto jet = f.parameters("jetgen");
    seeds.push_back(jet.has("seed") ? jet.real("seed") : NAN);
  }
  const ScatterResult r = analyse_scatter(samples, spec.bins, spec.choice);
  if (spec.choice.select == "deflected")
    for (std::size_t k = 0; k < files.size(); ++k)
      if (r.kept_counts[k] == 0)
        fail("{}: none of its {} scattered grain{} has psi > --min-psi {:g} (--select deflected "
             "needs one or more per seed)",
             files[k].path(), r.counts[k], r.counts[k] == 1 ? "" : "s", spec.choice.min_psi);
  std::vector<const io::InputFile*> inputs_of;
  for (const auto& f : files) inputs_of.push_back(&f);
  const Unfinished unfinished = find_unfinished(inputs_of, prov.tool, [&](std::size_t k) {
    return fmt::format("its /scattered holds only the {} grain{} thrown off before it stopped{}", r.counts[k],
                       r.counts[k] == 1 ? "" : "s", files.size() > 1 ? ", pooled with the other seeds'" : "");
  });

  io::OutputFile out(output, prov);
  for (const auto& f : files) out.copy_parameters_from(f);
  Parameters par;
  std::string inputs;
  for (const auto& p : spec.inputs) inputs += (inputs.empty() ? "" : " ") + p;
  par.set("inputs", inputs);
  par.set("seeds", seeds);
  if (spec.tmin) par.set("tmin", *spec.tmin);
  if (spec.tmax) par.set("tmax", *spec.tmax);
  par.set("bins", spec.bins);
  par.set("select", spec.choice.select);
  par.set("min_psi", spec.choice.min_psi);
  par.set("estimator", spec.choice.estimator);
  par.set("direction", spec.direction);
  unfinished.record(par);
  par.set("v_n_normalisation", "v_n = <cos n phi> (v_0 = 1); dN/dphi = (N/2pi)(1 + 2 sum v_n cos n phi)");
  par.set("phi_convention", "azimuth of the velocity, atan2(v_x, v_y), from the y axis");
  par.set("sem_convention", "over seeds: sample std of per-seed values / sqrt(seeds); 0 with one seed");
  out.write_parameters(par);

  h5::Handle g = h5::create_group(out.root(), "scatter");
  put(g, "psi", r.psi);
  put(g, "phi", r.phi);
  put(g, "counts", r.counts);
  put(g, "psi0", r.psi0);
  put(g, "psi0_sem", r.psi0_sem);
  put(g, "psi0_sem_grains", r.psi0_sem_grains);
  put(g, "psi0_seed", r.psi0_seed);
  put(g, "psi_mean", r.psi_mean);
  put(g, "psi_mean_sem", r.psi_mean_sem);
  put(g, "psi_mean_sem_grains", r.psi_mean_sem_grains);
  put(g, "psi_mean_seed", r.psi_mean_seed);
  put(g, "v_n", r.v_n);
  put(g, "v_n_sem", r.v_n_sem);
  put(g, "v_n_sem_grains", r.v_n_sem_grains);
  std::vector<double> vs;
  for (const auto& a : r.v_n_seed) vs.insert(vs.end(), a.begin(), a.end());
  h5::write_dataset(g, "v_n_seed", vs.data(), {r.v_n_seed.size(), static_cast<h5::Size>(kHarmonics)});
  put(g, "psi_edges", r.psi_edges);
  put(g, "psi_hist", r.psi_hist);
  put(g, "psi_pdf", r.psi_pdf);
  put(g, "phi_edges", r.phi_edges);
  put(g, "phi_hist", r.phi_hist);
  put(g, "dN_dphi", r.dN_dphi);
  put(g, "X", geo.X);
  put(g, "D_tar", geo.D_tar);
  put(g, "D_jet", geo.D_jet);
  put(g, "eps", geo.eps);
  put(g, "X_built", geo.X_built);
  put(g, "D_tar_built", geo.D_tar_built);
  h5::write_attr(g, "X_built", std::string("D_tar_built / D_jet; D_tar_built = 2 (largest anchor distance "
                                           "from the axis + d/2), the target that was built"));
  h5::write_attr(g, "v_n_normalisation", std::string("<cos n phi>"));
  h5::write_attr(g, "psi0", r.chosen == "psi0_mean_all"
                                ? std::string("atan2(<v_r>, <-v_z>) pooled over all grains of all seeds")
                                : "candidates/" + r.chosen + " (/parameters/scatter select, min_psi, estimator)");
  {
    h5::Handle c = h5::create_group(g, "candidates");
    for (const auto& k : r.candidates) {
      put(c, k.name, k.value);
      put(c, k.name + "_sem", k.sem);
      put(c, k.name + "_sem_grains", k.sem_grains);
      put(c, k.name + "_seed", k.seed);
    }
    put(c, "kept_counts", r.kept_counts);
    put(c, "kept_fraction", r.kept_fraction);
    put(c, "kept_fraction_sem", r.kept_fraction_sem);
    put(c, "kept_fraction_sem_grains", r.kept_fraction_sem_grains);
    put(c, "kept_fraction_seed", r.kept_fraction_seed);
    put(c, "min_psi", spec.choice.min_psi);
    h5::write_attr(c, "names", std::string("psi0_<estimator>_<selection>: estimator mean = atan2(<v_r>, <-v_z>), "
                                           "peak = argmax dN/dpsi, peak_omega = argmax dN/dOmega, median = "
                                           "median of psi; selection all, or deflected = psi > min_psi"));
    h5::write_attr(c, "peak_kernel",
                   fmt::format("Gaussian, std pi/bins, on {} nodes per bin (at most {}), reflected at 0 "
                               "and pi, parabola through the largest node and its neighbours",
                               kPeakSubdivisions, kPeakMaxNodes));
    h5::write_attr(c, "grain_errors", fmt::format("*_sem_grains: delta method (mean), std over {} bootstrap "
                                                  "resamples of the pooled grains (peak, peak_omega, median)",
                                                  kGrainBootstrap));
    h5::write_attr(c, "chosen", r.chosen);
    h5::write_attr(c, "kept", std::string("grains with psi > min_psi: counts per seed, fraction of all"));
  }
  h5::write_attr(g, "sem", std::string("*_sem: over seeds, sample std of per-seed values / sqrt(seeds), 0 "
                                       "with one seed; *_sem_grains: grain-level error of the pooled value"));
  h5::write_attr(g, "phi", std::string("azimuth of the velocity from the y axis, atan2(v_x, v_y), in (-pi, pi]"));
  h5::write_attr(g, "histograms", std::string("*_hist: counts per bin between *_edges; psi_pdf and dN_dphi: "
                                              "(1/N) dN/dx, integral 1"));

  std::int64_t total = 0;
  for (auto c : r.counts) total += c;
  std::vector<std::string> head = {"X", "eps", "D_tar", "D_jet", "seeds", "grains", "psi0",
                                   "psi0_sem", "psi_mean", "psi_mean_sem"};
  std::vector<std::string> row = {io::cell(geo.X), io::cell(geo.eps), io::cell(geo.D_tar),
                                  io::cell(geo.D_jet), std::to_string(files.size()),
                                  std::to_string(total), io::cell(r.psi0), io::cell(r.psi0_sem),
                                  io::cell(r.psi_mean), io::cell(r.psi_mean_sem)};
  for (int k = 0; k < kHarmonics; ++k) {
    head.push_back(fmt::format("v_{}", k));
    head.push_back(fmt::format("v_{}_sem", k));
    row.push_back(io::cell(r.v_n[static_cast<std::size_t>(k)]));
    row.push_back(io::cell(r.v_n_sem[static_cast<std::size_t>(k)]));
  }
  head.push_back("X_built");
  row.push_back(io::cell(geo.X_built));
  io::TsvFile tsv(io::tsv_beside(output), head, {row});
  out.commit();
  tsv.commit();
  // Warnings once the outputs are in place, so that a failure up to the last write is one line.
  std::fputs(unfinished.notes.c_str(), stderr);
}

}  // namespace gj::analysis
