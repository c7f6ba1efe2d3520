#include "theory/fitkin.hpp"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <set>

#include "core/error.hpp"
#include "io/tsv.hpp"
#include "theory/fit.hpp"
#include "theory/kinetic.hpp"

namespace gj::theory {

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Columns of equal length, written as datasets of one HDF5 group and as one TSV table.
struct Table {
  std::vector<std::string> names;
  std::vector<std::vector<double>> cols;
  std::vector<double>& col(const std::string& name) {
    for (std::size_t i = 0; i < names.size(); ++i)
      if (names[i] == name) return cols[i];
    names.push_back(name);
    cols.emplace_back();
    return cols.back();
  }
  [[nodiscard]] std::size_t rows() const { return cols.empty() ? 0 : cols.front().size(); }
  void write(h5::Id group) const {
    for (std::size_t i = 0; i < names.size(); ++i)
      h5::write_dataset(group, names[i], cols[i].data(), {cols[i].size()});
  }
  [[nodiscard]] std::vector<std::vector<std::string>> cells() const {
    std::vector<std::vector<std::string>> out(rows());
    for (std::size_t r = 0; r < rows(); ++r)
      for (const auto& c : cols) out[r].push_back(io::cell(c[r]));
    return out;
  }
};

void check_inputs(const std::vector<std::string>& inputs, const char* what) {
  if (inputs.empty()) throw UsageError(fmt::format("give at least one {} file", what));
  std::set<std::string> seen;
  for (const auto& f : inputs) {
    std::error_code ec;
    const auto canon = std::filesystem::weakly_canonical(f, ec).string();
    if (!seen.insert(ec ? f : canon).second) fail("{}: given twice", f);
  }
}

std::string joined(const std::vector<std::string>& v) {
  std::string s;
  for (const auto& x : v) s += (s.empty() ? "" : " ") + x;
  return s;
}

// Refuses an e_bar outside [0, 1]: the small-friction expansion grows again past its minimum at
// mu = pi/18 and leaves [0, 1] (e = 0.75: above mu = 0.468), where it no longer means anything.
void check_e_bar(double ee, double e, double mu, const std::string& where) {
  if (!(ee >= 0 && ee <= 1))
    fail("{}e_bar = e - (pi/2) mu + (9/2) mu^2 = {:g} for e = {:g}, mu = {:g} is outside [0, 1] "
         "(the small-friction expansion does not hold)",
         where, ee, e, mu);
}

// e_eff for a file's /parameters/demrun, refusing e_bar outside [0, 1].
double theory_e(double e, double mu, const std::string& where) {
  if (!(e >= 0 && e <= 1)) fail("{}: e = {:g} is out of range [0, 1]", where, e);
  if (!(mu >= 0)) fail("{}: mu = {:g} must be >= 0", where, mu);
  const double ee = effective_e(e, mu);
  check_e_bar(ee, e, mu, where + ": ");
  return ee;
}

// The theory curves at each e_eff, as /<group>/theory and a TSV "<output>.theory.tsv".
Table theory_curves(const std::vector<double>& e_effs) {
  Table t;
  for (double e : e_effs)
    for (int i = 0; i < 128; ++i) {
      const double phi = 0.005 * i;
      t.col("e").push_back(e);
      t.col("phi").push_back(phi);
      t.col("chi").push_back(chi(phi));
      t.col("pressure").push_back(pressure_ratio(phi, e));
      t.col("eta_star").push_back(eta_star(phi, e));
    }
  return t;
}

// A meshstats output, read and checked.
struct Mesh {
  std::string path;
  std::vector<double> r_edges;
  std::size_t rings = 0;
  double e = 0, mu = 0, e_eff = 0, m = 1, d = 1;
  std::optional<double> r_tar;
  std::map<std::string, std::vector<double>> f, sem;
  std::vector<double> sigma, sigma_sem;  // [rings][3][3], (r, theta, z)
};

Mesh load_mesh(const io::InputFile& in, const std::vector<std::string>& fields) {
  Mesh m;
  m.path = in.path();
  if (!in.has("mesh") || !in.has("fields"))
    fail("{}: not a meshstats output (no /mesh and /fields)", in.path());
  m.r_edges = in.reals("mesh/r_edges", {0});
  if (m.r_edges.size() < 2) fail("{}: /mesh/r_edges has fewer than 2 edges", in.path());
  for (std::size_t i = 1; i < m.r_edges.size(); ++i)
    if (!(m.r_edges[i] > m.r_edges[i - 1])) fail("{}: /mesh/r_edges is not increasing", in.path());
  m.rings = m.r_edges.size() - 1;
  const h5::Size k = m.rings;
  for (const auto& name : fields) {
    m.f[name] = in.reals("fields/" + name, {k});
    m.sem[name] = in.reals("fields/" + name + "_sem", {k});
  }
  m.sigma = in.reals("fields/sigma", {k, 3, 3});
  m.sigma_sem = in.reals("fields/sigma_sem", {k, 3, 3});
  const Parameters run = in.parameters("demrun");
  const std::string w = in.path() + ": /parameters/demrun";
  m.e = run.real("e", w);
  m.mu = run.real("mu", w);
  m.e_eff = theory_e(m.e, m.mu, w);
  if (const auto u = in.maybe_parameters("units")) {
    if (u->has("m")) m.m = u->real("m");
    if (u->has("d")) m.d = u->real("d");
  }
  if (const auto wall = in.maybe_parameters("wallgen"); wall && wall->has("diameter"))
    m.r_tar = wall->real("diameter", in.path() + ": /parameters/wallgen") / 2;
  return m;
}

std::vector<Mesh> load_meshes(const MeshSpec& spec, const std::vector<std::string>& fields,
                              std::vector<io::InputFile>& files) {
  spec.validate();
  files.reserve(spec.inputs.size());
  for (const auto& p : spec.inputs) files.emplace_back(p);
  std::vector<Mesh> meshes;
  for (const auto& f : files) meshes.push_back(load_mesh(f, fields));
  return meshes;
}

std::vector<double> distinct_e(const std::vector<Mesh>& meshes) {
  std::vector<double> e;
  for (const auto& m : meshes)
    if (std::find(e.begin(), e.end(), m.e_eff) == e.end()) e.push_back(m.e_eff);
  return e;
}

// x/y with its first-order error from independent relative errors.
double rel2(double s, double x) { return x != 0 ? (s / x) * (s / x) : kNaN; }

// Writes the table (/<group>), the theory curves (/<group>/theory) and the two TSVs, commits.
void finish(io::OutputFile& out, const std::string& group, const Table& t,
            const std::vector<Mesh>& meshes, const std::string& output,
            const std::vector<std::pair<std::string, std::string>>& notes) {
  h5::Handle g = h5::require_group(out.root(), group);
  t.write(g);
  for (const auto& [k, v] : notes) h5::write_attr(g, k, v);
  const Table curves = theory_curves(distinct_e(meshes));
  h5::Handle gc = h5::create_group(g, "theory");
  curves.write(gc);
  const auto tsvs = tsvs_beside(output, false);
  io::TsvFile tsv(tsvs[0], t.names, t.cells());
  io::TsvFile tsv_theory(tsvs[1], curves.names, curves.cells());
  out.commit();
  tsv.commit();
  tsv_theory.commit();
}

void write_provenance(io::OutputFile& out, const std::vector<io::InputFile>& files,
                      const std::vector<std::string>& inputs, Parameters extra = {}) {
  for (const auto& f : files) out.copy_parameters_from(f);
  extra.set("inputs", joined(inputs));
  out.write_parameters(extra);
}

std::size_t idx(std::size_t ring, int a, int b) {
  return 9 * ring + 3 * static_cast<std::size_t>(a) + static_cast<std::size_t>(b);
}
constexpr int kR = 0, kZ = 2;  // (r, theta, z) components

}  // namespace

// --- theory, ebar ------------------------------------------------------------------------------

void TheorySpec::validate() const {
  if (!(e >= 0 && e <= 1)) fail("--e {:g} is out of range [0, 1]", e);
  if (phi.empty()) throw UsageError("give --phi LIST (comma-separated packing fractions)");
  for (double p : phi)
    if (!(p >= 0 && p < kPhiJam)) fail("--phi {:g} is out of range [0, {:g})", p, kPhiJam);
}

std::string theory_table(const TheorySpec& spec) {
  spec.validate();
  Table t;
  for (double p : spec.phi) {
    t.col("phi").push_back(p);
    t.col("chi").push_back(chi(p));
    t.col("pressure").push_back(pressure_ratio(p, spec.e));
    t.col("eta_star").push_back(eta_star(p, spec.e));
    t.col("eta_k_star").push_back(eta_k_star(p, spec.e));
    t.col("nu_eta_star").push_back(nu_eta_star(p, spec.e));
    t.col("zeta_star").push_back(zeta_star(p, spec.e));
    t.col("gamma_star").push_back(gamma_star(p, spec.e));
    t.col("c_star").push_back(c_star(spec.e));
  }
  return io::tsv_text(t.names, t.cells());
}

void EbarSpec::validate() const {
  if (!(e >= 0 && e <= 1)) fail("--e {:g} is out of range [0, 1]", e);
  if (!(mu >= 0 && std::isfinite(mu))) fail("--mu {:g} must be a finite number >= 0", mu);
  if (!(beta0 >= -1 && beta0 <= 1)) fail("--beta0 {:g} is out of range [-1, 1]", beta0);
}

std::string ebar_text(const EbarSpec& spec) {
  spec.validate();
  if (spec.full) {
    const double ee = e_bar_full(spec.e, spec.mu, spec.beta0);
    if (!(ee >= 0 && ee <= 1))
      fail("the full Jenkins-Zhang e_bar = {:g} for e = {:g}, mu = {:g}, beta0 = {:g} is outside [0, 1] "
           "(it holds for nearly elastic grains)",
           ee, spec.e, spec.mu, spec.beta0);
    return io::cell(ee) + "\n";
  }
  const double ee = e_bar(spec.e, spec.mu);
  check_e_bar(ee, spec.e, spec.mu, "");
  return io::cell(ee) + "\n";
}

// --- psi0 --------------------------------------------------------------------------------------

std::vector<std::string> tsvs_beside(const std::string& output, bool psi0) {
  return {io::tsv_beside(output), io::tsv_beside(output, psi0 ? ".curve" : ".theory")};
}

void Psi0FitSpec::validate() const {
  check_inputs(inputs, "scatter");
  if (points < 2 || points > 1000000) fail("--points {} is out of range [2, 1000000]", points);
  if (sem != "seeds" && sem != "grains") fail("--sem '{}' is unknown (choose seeds or grains)", sem);
  if (bootstrap < 0 || bootstrap > 1000000) fail("--bootstrap {} is out of range [0, 1000000]", bootstrap);
  if (x != "nominal" && x != "built") fail("--x '{}' is unknown (choose nominal or built)", x);
}

void run_fit_psi0(const Psi0FitSpec& spec, const std::string& output, const io::Provenance& prov) {
  spec.validate();
  std::vector<io::InputFile> files;
  files.reserve(spec.inputs.size());
  std::vector<double> X, psi0, sem;
  std::vector<std::vector<double>> per_seed;  // each point's psi0 per seed, for the bootstrap
  const std::string sem_name = spec.sem == "grains" ? "psi0_sem_grains" : "psi0_sem";
  for (const auto& p : spec.inputs) {
    files.emplace_back(p);
    const auto& in = files.back();
    if (!in.has("scatter")) fail("{}: not a scatter output (no /scatter group)", in.path());
    const std::string x_name = spec.x == "built" ? "scatter/X_built" : "scatter/X";
    if (!in.has(x_name))
      fail("{}: no /{} (a scatter output of an earlier version; --x built needs scatter to be rerun)",
           in.path(), x_name);
    X.push_back(in.real(x_name));
    psi0.push_back(in.real("scatter/psi0"));
    sem.push_back(in.real("scatter/" + sem_name));
    if (!(X.back() > 0)) fail("{}: /{} = {:g} must be > 0", in.path(), x_name, X.back());
    if (sem.back() < 0) fail("{}: /scatter/{} = {:g} is negative", in.path(), sem_name, sem.back());
    if (spec.bootstrap > 0)  // (absent from synthetic files: then no bootstrap)
      per_seed.push_back(in.has("scatter/psi0_seed") ? in.reals("scatter/psi0_seed", {0}) : std::vector<double>{});
  }
  // The fit's own count (fit_points_needed), said up front with what it means for scatter.
  const auto distinct = std::set<double>(X.begin(), X.end()).size();
  const bool all_sem = std::all_of(sem.begin(), sem.end(), [](double s) { return s > 0; });
  const auto need = static_cast<std::size_t>(fit_points_needed(kPsi0Constants, all_sem));
  if (distinct < static_cast<std::size_t>(kPsi0Constants) || X.size() < need)
    fail("fit: psi0(X) has {} constants; give scatter outputs at {} or more distinct X, {} or more in all ({} "
         "where every psi0_sem > 0, i.e. 2+ seeds each; {} where one is 0, as with one seed) (got {} at {} X)",
         kPsi0Constants, kPsi0Constants, need, fit_points_needed(kPsi0Constants, true),
         fit_points_needed(kPsi0Constants, false), X.size(), distinct);
  const FitResult r = fit_psi0(X, psi0, sem);

  const std::size_t seeds_min = per_seed.empty() ? 0 : std::min_element(per_seed.begin(), per_seed.end(),
      [](const auto& a, const auto& b) { return a.size() < b.size(); })->size();
  const bool boot = spec.bootstrap > 0 && seeds_min >= 2;
  const Psi0Bootstrap bs = boot ? bootstrap_psi0(X, psi0, sem, per_seed, spec.bootstrap, spec.seed) : Psi0Bootstrap{};
  const Eigen::Vector3d &boot_err = bs.err, &boot_lo = bs.lo, &boot_hi = bs.hi;
  const std::int64_t boot_failed = bs.failed;

  io::OutputFile out(output, prov);
  Parameters par;
  par.set("model", "psi0 = sqrt(C0'^2 (1 - exp(-C1^2 X^2 / C0'^2))) + C2, C0' = C0 - C2");
  par.set("weights", r.weighted ? "1/" + sem_name + "^2; covariance (J^T W J)^-1"
                                : "equal (a " + sem_name + " is 0); covariance scaled by chi2/dof");
  par.set("branch", "C1 >= 0 and C0 >= C2 (the model depends on C1^2 and (C0 - C2)^2 only)");
  par.set("points", std::int64_t{spec.points});
  par.set("sem", spec.sem);
  par.set("x", spec.x);
  par.set("bootstrap", std::int64_t{spec.bootstrap});
  par.set("seed", static_cast<std::int64_t>(spec.seed));
  par.set("bootstrap_method", boot ? "each point's per-seed psi0 resampled with replacement, the fit repeated"
                                   : "none (--bootstrap 0, or a point with fewer than 2 seeds)");
  write_provenance(out, files, spec.inputs, par);
  h5::Handle g = h5::create_group(out.root(), "fit");
  const char* names[3] = {"C0", "C1", "C2"};
  for (int k = 0; k < 3; ++k) {
    const double v = r.p(k), e = r.err(k);
    h5::write_dataset(g, names[k], &v, {});
    h5::write_dataset(g, std::string(names[k]) + "_err", &e, {});
    h5::write_dataset(g, std::string(names[k]) + "_err_bootstrap", &boot_err(k), {});
    const double band[2] = {boot_lo(k), boot_hi(k)};
    h5::write_dataset(g, std::string(names[k]) + "_bootstrap_16_84", band, {2});
  }
  h5::write_dataset(g, "bootstrap_failed", &boot_failed, {}, {h5::Storage::i64, false});
  Eigen::Matrix3d cov = r.cov;  // column-major, symmetric: row-major is the same
  h5::write_dataset(g, "covariance", cov.data(), {3, 3});
  const double chi2 = r.chi2;
  const auto dof = static_cast<std::int64_t>(r.dof);
  const auto weighted = static_cast<std::int64_t>(r.weighted);
  h5::write_dataset(g, "chi2", &chi2, {});
  h5::write_dataset(g, "dof", &dof, {}, {h5::Storage::i64, false});
  h5::write_dataset(g, "weighted", &weighted, {}, {h5::Storage::i64, false});
  Table data;
  for (std::size_t i = 0; i < X.size(); ++i) {
    data.col("X").push_back(X[i]);
    data.col("psi0").push_back(psi0[i]);
    data.col("psi0_sem").push_back(sem[i]);
    data.col("psi0_fit").push_back(psi0_model(X[i], r.p(0), r.p(1), r.p(2)));
  }
  h5::Handle gd = h5::create_group(g, "data");
  data.write(gd);
  Table curve;
  const double xmax = 1.25 * *std::max_element(X.begin(), X.end());
  for (int i = 0; i < spec.points; ++i) {
    const double x = xmax * i / (spec.points - 1);
    curve.col("X").push_back(x);
    curve.col("psi0").push_back(psi0_model(x, r.p(0), r.p(1), r.p(2)));
  }
  h5::Handle gcv = h5::create_group(g, "curve");
  curve.write(gcv);
  Table consts;
  for (int k = 0; k < 3; ++k) {
    consts.col(names[k]).push_back(r.p(k));
    consts.col(std::string(names[k]) + "_err").push_back(r.err(k));
    consts.col(std::string(names[k]) + "_err_bootstrap").push_back(boot_err(k));
  }
  consts.col("cov_C0_C1").push_back(r.cov(0, 1));
  consts.col("cov_C0_C2").push_back(r.cov(0, 2));
  consts.col("cov_C1_C2").push_back(r.cov(1, 2));
  consts.col("chi2").push_back(r.chi2);
  consts.col("dof").push_back(r.dof);
  consts.col("weighted").push_back(r.weighted ? 1 : 0);
  consts.col("points").push_back(static_cast<double>(X.size()));
  const auto tsvs = tsvs_beside(output, true);
  io::TsvFile tsv(tsvs[0], consts.names, consts.cells());
  io::TsvFile tsv_curve(tsvs[1], curve.names, curve.cells());
  out.commit();
  tsv.commit();
  tsv_curve.commit();
}

// --- eos, viscosity, yield ---------------------------------------------------------------------

void MeshSpec::validate() const { check_inputs(inputs, "meshstats"); }

void run_eos(const MeshSpec& spec, const std::string& output, const io::Provenance& prov) {
  std::vector<io::InputFile> files;
  const auto meshes = load_meshes(spec, {"n", "phi", "T_r", "T_theta", "T_z", "T_g", "P"}, files);
  Table t;
  for (std::size_t fi = 0; fi < meshes.size(); ++fi) {
    const Mesh& m = meshes[fi];
    for (std::size_t k = 0; k < m.rings; ++k) {
      auto F = [&](const char* n) { return m.f.at(n)[k]; };
      auto S = [&](const char* n) { return m.sem.at(n)[k]; };
      t.col("file").push_back(static_cast<double>(fi));
      t.col("ring").push_back(static_cast<double>(k));
      t.col("r_lo").push_back(m.r_edges[k]);
      t.col("r_hi").push_back(m.r_edges[k + 1]);
      t.col("phi").push_back(F("phi"));
      t.col("phi_sem").push_back(S("phi"));
      t.col("e").push_back(m.e);
      t.col("mu").push_back(m.mu);
      t.col("e_eff").push_back(m.e_eff);
      const double n = F("n");
      // P/(n T_g) and P_a/(n T_a), a = r, theta, z (P_a = sigma_aa).
      const double Zg = F("P") / (n * F("T_g"));
      t.col("Z").push_back(Zg);
      t.col("Z_sem").push_back(std::abs(Zg) * std::sqrt(rel2(S("P"), F("P")) + rel2(S("n"), n) +
                                                        rel2(S("T_g"), F("T_g"))));
      const char* T[3] = {"T_r", "T_theta", "T_z"};
      const char* lab[3] = {"Z_r", "Z_theta", "Z_z"};
      for (int a = 0; a < 3; ++a) {
        const double Pa = m.sigma[idx(k, a, a)], sPa = m.sigma_sem[idx(k, a, a)];
        const double Za = Pa / (n * F(T[a]));
        t.col(lab[a]).push_back(Za);
        t.col(std::string(lab[a]) + "_sem")
            .push_back(std::abs(Za) * std::sqrt(rel2(sPa, Pa) + rel2(S("n"), n) + rel2(S(T[a]), F(T[a]))));
      }
      t.col("Z_theory").push_back(pressure_ratio(F("phi"), m.e_eff));
    }
  }
  io::OutputFile out(output, prov);
  write_provenance(out, files, spec.inputs);
  finish(out, "eos", t, meshes, output,
         {{"Z", "P / (n T_g)"},
          {"Z_a", "P_a / (n T_a), P_a = sigma_aa, a = r, theta, z"},
          {"Z_theory", "1 + 2 phi (1 + e_eff) chi(phi); e_eff = e (mu = 0) or e_bar(e, mu)"}});
}

namespace {
// OLS line y = a + b x; NaN when fewer than 2 distinct x.
std::pair<double, double> line_fit(const std::vector<double>& x, const std::vector<double>& y) {
  const auto n = static_cast<double>(x.size());
  if (x.size() < 2) return {kNaN, kNaN};
  double sx = 0, sy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sx += x[i];
    sy += y[i];
  }
  const double mean_x = sx / n, mean_y = sy / n;
  double sxx = 0, sxy = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    sxx += (x[i] - mean_x) * (x[i] - mean_x);
    sxy += (x[i] - mean_x) * (y[i] - mean_y);
  }
  if (sxx == 0) return {kNaN, kNaN};
  const double b = sxy / sxx;
  return {mean_y - b * mean_x, b};
}

// The rings inside 0.2 R_tar < r < R_tar (whole rings, relative tolerance 1e-9).
std::vector<std::size_t> band(const Mesh& m) {
  if (!m.r_tar)
    fail("{}: no /parameters/wallgen diameter, so the target radius (ring band 0.2 R_tar < r < "
         "R_tar) is unknown",
         m.path);
  const double R = *m.r_tar, tol = 1e-9 * R;
  std::vector<std::size_t> k;
  for (std::size_t i = 0; i < m.rings; ++i)
    if (m.r_edges[i] >= 0.2 * R - tol && m.r_edges[i + 1] <= R + tol) k.push_back(i);
  if (k.empty())
    fail("{}: no ring of /mesh/r_edges lies inside 0.2 R_tar < r < R_tar (R_tar = {:g})", m.path, R);
  return k;
}
}  // namespace

void run_viscosity(const MeshSpec& spec, const std::string& output, const io::Provenance& prov) {
  std::vector<io::InputFile> files;
  const auto meshes = load_meshes(spec, {"phi", "T_g", "D_rz"}, files);
  std::vector<std::vector<std::size_t>> bands;
  for (const auto& m : meshes) bands.push_back(band(m));
  Table t;
  std::vector<double> all_D, all_s, slopes, intercepts;
  for (std::size_t fi = 0; fi < meshes.size(); ++fi) {
    const Mesh& m = meshes[fi];
    std::vector<double> Ds, ss;
    for (std::size_t k : bands[fi]) {
      Ds.push_back(m.f.at("D_rz")[k]);
      ss.push_back(m.sigma[idx(k, kR, kZ)]);
    }
    const auto [a, b] = line_fit(Ds, ss);
    slopes.push_back(b);
    intercepts.push_back(a);
    all_D.insert(all_D.end(), Ds.begin(), Ds.end());
    all_s.insert(all_s.end(), ss.begin(), ss.end());
    for (std::size_t k : bands[fi]) {
      const double phi = m.f.at("phi")[k], T = m.f.at("T_g")[k], D = m.f.at("D_rz")[k];
      const double sT = m.sem.at("T_g")[k], sD = m.sem.at("D_rz")[k];
      const double s = m.sigma[idx(k, kR, kZ)], ss_ = m.sigma_sem[idx(k, kR, kZ)];
      const double eta = -s / D;  // study's convention sigma_rz = -eta D_rz
      const double eta0 = eta_scale(T, m.m, m.d);
      const double es = eta / eta0;
      const double es_sem = std::abs(es) * std::sqrt(rel2(ss_, s) + rel2(sD, D) + rel2(sT, 2 * T));
      t.col("file").push_back(static_cast<double>(fi));
      t.col("ring").push_back(static_cast<double>(k));
      t.col("r_lo").push_back(m.r_edges[k]);
      t.col("r_hi").push_back(m.r_edges[k + 1]);
      t.col("phi").push_back(phi);
      t.col("phi_sem").push_back(m.sem.at("phi")[k]);
      t.col("T_g").push_back(T);
      t.col("T_g_sem").push_back(sT);
      t.col("D_rz").push_back(D);
      t.col("D_rz_sem").push_back(sD);
      t.col("sigma_rz").push_back(s);
      t.col("sigma_rz_sem").push_back(ss_);
      t.col("sigma_zr").push_back(m.sigma[idx(k, kZ, kR)]);
      t.col("eta_study").push_back(eta);
      t.col("eta_star_study").push_back(es);
      t.col("eta_star_study_sem").push_back(es_sem);
      t.col("eta_star_newtonian").push_back(es / 2);
      t.col("eta_star_newtonian_sem").push_back(es_sem / 2);
      t.col("e_eff").push_back(m.e_eff);
      t.col("eta_star_theory").push_back(eta_star(phi, m.e_eff));
      t.col("naive_slope").push_back(b);
      t.col("naive_intercept").push_back(a);
    }
  }
  const auto [a_all, b_all] = line_fit(all_D, all_s);
  io::OutputFile out(output, prov);
  Parameters par;
  par.set("ring_band", "rings wholly inside 0.2 R_tar < r < R_tar, R_tar = wallgen diameter / 2");
  write_provenance(out, files, spec.inputs, par);
  {
    h5::Handle g = h5::create_group(out.root(), "viscosity/naive");
    h5::write_dataset(g, "slope", slopes.data(), {slopes.size()});
    h5::write_dataset(g, "intercept", intercepts.data(), {intercepts.size()});
    h5::write_dataset(g, "slope_all", &b_all, {});
    h5::write_dataset(g, "intercept_all", &a_all, {});
    h5::write_attr(g, "meaning",
                   std::string("least-squares line sigma_rz = intercept + slope D_rz over the band's "
                               "rings, per file and over all files; -slope is a naive eta"));
  }
  finish(out, "viscosity", t, meshes, output,
         {{"eta_star_study", "-sigma_rz / (D_rz eta_0), study's convention sigma_rz = -eta D_rz"},
          {"eta_star_newtonian", "-sigma_rz / (2 D_rz eta_0), Newtonian convention sigma_rz = -2 eta D_rz"},
          {"eta_0", "(5 / (16 d^2)) sqrt(m T_g / pi)"},
          {"eta_star_theory", "Garzo-Dufty eta*(phi, e_eff), docs/MODEL.md; compare with eta_star_study"}});
}

void run_yield(const MeshSpec& spec, const std::string& output, const io::Provenance& prov) {
  std::vector<io::InputFile> files;
  const auto meshes = load_meshes(spec, {"phi", "T_g", "D_rz"}, files);
  Table t;
  for (std::size_t fi = 0; fi < meshes.size(); ++fi) {
    const Mesh& m = meshes[fi];
    for (std::size_t k = 0; k < m.rings; ++k) {
      const double phi = m.f.at("phi")[k], T = m.f.at("T_g")[k], D = m.f.at("D_rz")[k];
      const double sphi = m.sem.at("phi")[k], sT = m.sem.at("T_g")[k], sD = m.sem.at("D_rz")[k];
      const double s = m.sigma[idx(k, kR, kZ)], ss = m.sigma_sem[idx(k, kR, kZ)];
      const double ek = eta_kin(phi, m.e_eff, T, m.m, m.d);
      const double sy = s + ek * D;
      // d eta*/d phi by central differences (one-sided at the ends of the domain).
      const double h = 1e-6;
      const double lo = std::max(0.0, phi - h), hi = std::min(kPhiJam - 1e-9, phi + h);
      const double deta = hi > lo ? (eta_star(hi, m.e_eff) - eta_star(lo, m.e_eff)) / (hi - lo) : kNaN;
      const double dphi = eta_scale(T, m.m, m.d) * deta * D;  // d sigma_Y / d phi
      const double dT = T > 0 ? ek * D / (2 * T) : kNaN;      // d sigma_Y / d T_g
      const double var = ss * ss + (ek * sD) * (ek * sD) + (dT * sT) * (dT * sT) + (dphi * sphi) * (dphi * sphi);
      t.col("file").push_back(static_cast<double>(fi));
      t.col("ring").push_back(static_cast<double>(k));
      t.col("r_lo").push_back(m.r_edges[k]);
      t.col("r_hi").push_back(m.r_edges[k + 1]);
      t.col("phi").push_back(phi);
      t.col("T_g").push_back(T);
      t.col("D_rz").push_back(D);
      t.col("sigma_rz").push_back(s);
      t.col("sigma_rz_sem").push_back(ss);
      t.col("e_eff").push_back(m.e_eff);
      t.col("eta_kin").push_back(ek);
      t.col("sigma_Y").push_back(sy);
      t.col("sigma_Y_sem").push_back(std::sqrt(var));
    }
  }
  io::OutputFile out(output, prov);
  write_provenance(out, files, spec.inputs);
  finish(out, "yield", t, meshes, output,
         {{"sigma_Y", "sigma_rz + eta_kin D_rz, eta_kin = (5/(16 d^2)) sqrt(m T_g/pi) eta*(phi, e_eff)"},
          {"sigma_Y_sem", "first-order propagation of the sems of sigma_rz, D_rz, T_g, phi (independent)"}});
}

}  // namespace gj::theory
