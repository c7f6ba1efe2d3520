// fitkin's subcommands (lib/theory/fitkin.hpp) on synthetic meshstats and scatter outputs whose
// answers are known: rings built to obey the theory exactly, psi0(X) with known constants.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <unistd.h>

#include "core/error.hpp"
#include "core/random.hpp"
#include "io/h5md.hpp"
#include "theory/fit.hpp"
#include "theory/fitkin.hpp"

namespace fs = std::filesystem;
using namespace gj::theory;

namespace {
constexpr double kPi = 3.14159265358979323846;

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("granjet-test-fitkin-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  fs::remove(p);
  fs::remove(fs::path(p).replace_extension(".tsv"));
  return p;
}

// The formulas of docs/MODEL.md typed here (as the program in THEORY_VALUES.md has them), for
// values the table does not hold; the test checks them against the table
// ("the typed theory formulas" below).
double chi_typed(double p) {
  const double pf = 0.49, pc = 0.64;
  if (p < pf) return (1 - p / 2) / std::pow(1 - p, 3);
  return (1 - pf / 2) * (pc - pf) / (std::pow(1 - pf, 3) * (pc - p));
}
double eta_star_typed(double p, double e) {
  const double c = chi_typed(p);
  const double cs = 32 * (1 - e) * (1 - 2 * e * e) / (81 - 17 * e + 30 * e * e * (1 - e));
  const double nu = c * (1 - (1 - e) * (1 - e) / 4) * (1 - cs / 64);
  const double zeta = 5 * c * (1 - e * e) * (1 + 3 * cs / 32) / 12;
  const double gamma = 128 * p * p * c * (1 + e) * (1 - cs / 32) / (5 * kPi);
  const double etak = (1 - 2 * (1 + e) * (1 - 3 * e) * p * c / 5) / (nu - zeta / 2);
  return etak * (1 + 4 * p * c * (1 + e) / 5) + 3 * gamma / 5;
}
double Z_typed(double p, double e) { return 1 + 2 * p * (1 + e) * chi_typed(p); }
double eta0_typed(double T) { return 5.0 / 16.0 * std::sqrt(T / kPi); }  // m = d = 1

double e_eff_typed(double e, double mu) { return mu == 0 ? e : e - kPi / 2 * mu + 4.5 * mu * mu; }

struct MeshOpts {
  double e = 0.75, mu = 0.0;
  bool demrun = true, wallgen = true, d_rz = true;
  double sigma_rz_sem = 0.0;
  double yield = 0.0;  // sigma_rz = yield - eta_kin D_rz
};

// Six rings of width R_tar/5 (R_tar = 11; the sixth outside the target), each obeying
// P_a = n T_a Z(phi, e_eff) and sigma_rz = yield - eta_kin D_rz exactly.
std::string write_mesh(const std::string& name, const MeshOpts& o) {
  const auto path = scratch(name).string();
  gj::io::OutputFile out(path, {"meshstats", "meshstats --test"});
  double ee = e_eff_typed(o.e, o.mu);
  if (!(ee >= 0 && ee <= 1)) ee = o.e;  // mu too large for e_bar: the rings are built at e
  const std::size_t k = 6;
  std::vector<double> edges, phi, n, Tr, Tt, Tz, Tg, P, D, sigma(9 * k, 0.0), sem(k, 0.0),
      sigma_sem(9 * k, 0.0);
  for (std::size_t i = 0; i <= k; ++i) edges.push_back(2.2 * static_cast<double>(i));
  for (std::size_t i = 0; i < k; ++i) {
    phi.push_back(0.55 - 0.06 * static_cast<double>(i));
    n.push_back(6 * phi[i] / kPi);
    Tr.push_back(0.010 + 0.002 * static_cast<double>(i));
    Tt.push_back(0.008 + 0.001 * static_cast<double>(i));
    Tz.push_back(0.012);
    Tg.push_back((Tr[i] + Tt[i] + Tz[i]) / 3);
    const double Z = Z_typed(phi[i], ee);
    sigma[9 * i + 0] = n[i] * Tr[i] * Z;
    sigma[9 * i + 4] = n[i] * Tt[i] * Z;
    sigma[9 * i + 8] = n[i] * Tz[i] * Z;
    P.push_back((sigma[9 * i] + sigma[9 * i + 4] + sigma[9 * i + 8]) / 3);
    D.push_back(-0.02 - 0.01 * static_cast<double>(i));
    sigma[9 * i + 2] = o.yield - eta0_typed(Tg[i]) * eta_star_typed(phi[i], ee) * D[i];  // sigma_rz
    sigma[9 * i + 6] = 1.1 * sigma[9 * i + 2];                       // sigma_zr
    sigma_sem[9 * i + 2] = o.sigma_rz_sem;
  }
  auto put = [&](const std::string& nm, const std::vector<double>& v) {
    gj::h5::write_dataset(out.root(), "fields/" + nm, v.data(), {v.size()});
    gj::h5::write_dataset(out.root(), "fields/" + nm + "_sem", sem.data(), {sem.size()});
  };
  gj::h5::write_dataset(out.root(), "mesh/r_edges", edges.data(), {edges.size()});
  const std::vector<double> z = {0, 5};
  gj::h5::write_dataset(out.root(), "mesh/z_edges", z.data(), {2});
  put("n", n);
  put("phi", phi);
  put("T_r", Tr);
  put("T_theta", Tt);
  put("T_z", Tz);
  put("T_g", Tg);
  put("P", P);
  if (o.d_rz) put("D_rz", D);
  gj::h5::write_dataset(out.root(), "fields/sigma", sigma.data(), {k, 3, 3});
  gj::h5::write_dataset(out.root(), "fields/sigma_sem", sigma_sem.data(), {k, 3, 3});
  if (o.demrun) {
    gj::Parameters run;
    run.set("e", o.e);
    run.set("mu", o.mu);
    gj::h5::Handle g = gj::h5::require_group(out.root(), "parameters/demrun");
    gj::h5::write_attrs(g, run);
  }
  if (o.wallgen) {
    gj::Parameters wall;
    wall.set("diameter", 22.0);
    gj::h5::Handle g = gj::h5::require_group(out.root(), "parameters/wallgen");
    gj::h5::write_attrs(g, wall);
  }
  out.write_parameters({});
  out.commit();
  return path;
}

gj::io::Provenance prov() { return {"fitkin", "fitkin --test"}; }
MeshSpec mesh_spec(std::vector<std::string> in) { return MeshSpec{std::move(in)}; }

std::size_t lines(const fs::path& p) {
  std::ifstream f(p);
  std::size_t n = 0;
  for (std::string s; std::getline(f, s);) ++n;
  return n;
}
}  // namespace

TEST_CASE("fitkin theory prints the columns phi chi pressure eta_star", "[fitkin]") {
  TheorySpec s;
  s.e = 0.75;
  s.phi = {0.1, 0.3};
  const std::string t = theory_table(s);
  CHECK(t.rfind("phi\tchi\tpressure\teta_star\t", 0) == 0);
  CHECK(std::count(t.begin(), t.end(), '\n') == 3);
  CHECK(t.find("\n0.3\t2.4781341") != std::string::npos);
  s.phi = {0.64};
  CHECK_THROWS_AS(theory_table(s), gj::InputError);
  CHECK(ebar_text({0.75, 0.2, false}).rfind("0.61584073", 0) == 0);
  // --full: the full Jenkins-Zhang value (test_kinetic.cpp checks the formula itself).
  CHECK(ebar_text({0.75, 0.2, true}).rfind("0.56706410", 0) == 0);
  CHECK(ebar_text({0.75, 0.2, true, -1.0}) == "0.75\n");  // smooth sticking: no friction
  CHECK(ebar_text({0.75, 0.0, true, 0.5}) == "0.75\n");
  CHECK(ebar_text({0.75, 0.2, false, 0.9}) == ebar_text({0.75, 0.2, false}));  // expansion: no beta0
  CHECK_THROWS_AS(ebar_text({0.75, 0.2, true, 1.5}), gj::InputError);
  CHECK_THROWS_AS(ebar_text({0.75, 0.2, true, -1.01}), gj::InputError);
  CHECK_THROWS_AS(ebar_text({1.2, 0.2, true}), gj::InputError);
}

TEST_CASE("fitkin eos recovers the equation of state of rings built to obey it", "[fitkin]") {
  for (const double mu : {0.0, 0.2}) {
    INFO("mu = " << mu);
    MeshOpts o;
    o.mu = mu;
    const auto m = write_mesh("eos-mesh.h5", o);
    const auto out = scratch("eos.h5").string();
    run_eos(mesh_spec({m}), out, prov());
    const gj::io::InputFile in(out);
    const auto Z = in.reals("eos/Z", {6}), Zt = in.reals("eos/Z_theory", {6});
    const auto Zr = in.reals("eos/Z_r", {6}), Zth = in.reals("eos/Z_theta", {6});
    const auto ee = in.reals("eos/e_eff", {6});
    for (std::size_t i = 0; i < 6; ++i) {
      const double want = Z_typed(0.55 - 0.06 * static_cast<double>(i), e_eff_typed(0.75, mu));
      CHECK(Z[i] == Approx(want).epsilon(1e-12));
      CHECK(Zt[i] == Approx(want).epsilon(1e-12));
      CHECK(Zr[i] == Approx(want).epsilon(1e-12));
      CHECK(Zth[i] == Approx(want).epsilon(1e-12));
      CHECK(ee[i] == Approx(e_eff_typed(0.75, mu)).epsilon(1e-15));
    }
    CHECK(in.has("eos/theory/eta_star"));
    CHECK(lines(fs::path(out).replace_extension(".tsv")) == 7);
    CHECK(lines(fs::path(out).parent_path() / "eos.theory.tsv") == 129);
  }
}

TEST_CASE("fitkin viscosity: eta* per ring in both conventions, the band, the naive slope", "[fitkin]") {
  MeshOpts o;
  o.mu = 0.2;
  o.sigma_rz_sem = 1e-4;
  const auto m = write_mesh("visc-mesh.h5", o);
  const auto out = scratch("visc.h5").string();
  run_viscosity(mesh_spec({m}), out, prov());
  const gj::io::InputFile in(out);
  // Rings wholly inside 0.2 R_tar < r < R_tar (R_tar = 11, dr = 2.2): rings 1..4.
  CHECK(in.reals("viscosity/ring", {0}) == std::vector<double>{1, 2, 3, 4});
  const auto es = in.reals("viscosity/eta_star_study", {4});
  const auto en = in.reals("viscosity/eta_star_newtonian", {4});
  const auto et = in.reals("viscosity/eta_star_theory", {4});
  const auto err = in.reals("viscosity/eta_star_study_sem", {4});
  const auto sig = in.reals("viscosity/sigma_rz", {4});
  for (std::size_t i = 0; i < 4; ++i) {
    const double want = eta_star_typed(0.55 - 0.06 * static_cast<double>(i + 1), e_eff_typed(0.75, 0.2));
    CHECK(es[i] == Approx(want).epsilon(1e-12));
    CHECK(et[i] == Approx(want).epsilon(1e-12));
    CHECK(en[i] == Approx(want / 2).epsilon(1e-12));
    CHECK(err[i] == Approx(es[i] * 1e-4 / std::abs(sig[i])).epsilon(1e-9));
  }
  CHECK(std::isfinite(in.real("viscosity/naive/slope_all")));
  CHECK(in.reals("viscosity/naive/slope", {1})[0] == in.real("viscosity/naive/slope_all"));
}

TEST_CASE("fitkin yield recovers the yield stress built into the rings", "[fitkin]") {
  MeshOpts o;
  o.yield = 0.0123;
  o.sigma_rz_sem = 2e-4;
  const auto m = write_mesh("yield-mesh.h5", o);
  const auto out = scratch("yield.h5").string();
  run_yield(mesh_spec({m}), out, prov());
  const gj::io::InputFile in(out);
  const auto sy = in.reals("yield/sigma_Y", {6}), se = in.reals("yield/sigma_Y_sem", {6});
  for (std::size_t i = 0; i < 6; ++i) {
    CHECK(sy[i] == Approx(0.0123).epsilon(1e-10));
    CHECK(se[i] == Approx(2e-4).epsilon(1e-12));  // only sigma_rz has an error here
  }
}

TEST_CASE("fitkin mesh subcommands refuse inputs lacking what they need", "[fitkin]") {
  const auto out = scratch("bad.h5").string();
  MeshOpts no_d;
  no_d.d_rz = false;
  const auto a = write_mesh("no-drz.h5", no_d);
  CHECK_THROWS_WITH(run_viscosity(mesh_spec({a}), out, prov()), Catch::Contains("/fields/D_rz"));
  CHECK_THROWS_WITH(run_yield(mesh_spec({a}), out, prov()), Catch::Contains("/fields/D_rz"));
  MeshOpts no_run;
  no_run.demrun = false;
  const auto b = write_mesh("no-demrun.h5", no_run);
  CHECK_THROWS_WITH(run_eos(mesh_spec({b}), out, prov()), Catch::Contains("/parameters/demrun"));
  MeshOpts strong;
  strong.mu = 1.0;
  const auto c = write_mesh("strong.h5", strong);
  CHECK_THROWS_WITH(run_eos(mesh_spec({c}), out, prov()), Catch::Contains("e_bar"));
  MeshOpts no_wall;
  no_wall.wallgen = false;
  const auto d = write_mesh("no-wall.h5", no_wall);
  CHECK_THROWS_WITH(run_viscosity(mesh_spec({d}), out, prov()), Catch::Contains("target radius"));
  CHECK_THROWS_AS(run_eos(mesh_spec({}), out, prov()), gj::UsageError);
  CHECK(!fs::exists(out));
  CHECK(!fs::exists(fs::path(out).replace_extension(".tsv")));
}

namespace {
std::string write_scatter_out(const std::string& name, double X, double psi0, double sem) {
  const auto path = scratch(name).string();
  gj::io::OutputFile out(path, {"scatter", "scatter --test"});
  gj::h5::write_dataset(out.root(), "scatter/X", &X, {});
  gj::h5::write_dataset(out.root(), "scatter/psi0", &psi0, {});
  gj::h5::write_dataset(out.root(), "scatter/psi0_sem", &sem, {});
  out.write_parameters({});
  out.commit();
  return path;
}
}  // namespace

// The paper's psi0(X) typed here (docs/MODEL.md), so that the data do not come from the code.
double psi0_paper(double X, double C0, double C1, double C2) {
  const double c = C0 - C2;
  return std::sqrt(c * c * (1 - std::exp(-C1 * C1 * X * X / (c * c)))) + C2;
}

TEST_CASE("fitkin psi0 fits scatter outputs at several X", "[fitkin]") {
  gj::Rng rng(gj::derive_seed(1, "test/fitkin/psi0"));
  const double C0 = 1.3, C1 = 0.7, C2 = 0.05, s = 0.01;
  std::vector<std::string> files;
  int i = 0;
  for (double X : {0.5, 0.8, 1.1, 1.5, 2.0, 2.8, 4.0, 5.5}) {
    const double u = 1 - rng.uniform(), v = rng.uniform();
    const double noise = s * std::sqrt(-2 * std::log(u)) * std::cos(2 * kPi * v);
    files.push_back(write_scatter_out(fmt::format("sc{}.h5", i++), X, psi0_paper(X, C0, C1, C2) + noise, s));
  }
  const auto out = scratch("fit.h5").string();
  run_fit_psi0({files, 50}, out, prov());
  const gj::io::InputFile in(out);
  const double truth[3] = {C0, C1, C2};
  const char* names[3] = {"C0", "C1", "C2"};
  for (int k = 0; k < 3; ++k) {
    const double p = in.real(fmt::format("fit/{}", names[k]));
    const double e = in.real(fmt::format("fit/{}_err", names[k]));
    INFO(names[k] << " = " << p << " +- " << e);
    CHECK(e > 0);
    CHECK(e < 0.2);
    CHECK(std::abs(p - truth[k]) < 3.5 * e);
  }
  CHECK(in.reals("fit/covariance", {3, 3}).size() == 9);
  CHECK(in.reals("fit/curve/psi0", {50}).size() == 50);
  // The curve is the paper's form at the fitted constants, over X in [0, 1.25 max X].
  const auto cx = in.reals("fit/curve/X", {50}), cy = in.reals("fit/curve/psi0", {50});
  CHECK(cx.front() == 0.0);
  CHECK(cx.back() == Approx(1.25 * 5.5).epsilon(1e-12));
  for (std::size_t j = 0; j < 50; ++j)
    CHECK(cy[j] == Approx(psi0_paper(cx[j], in.real("fit/C0"), in.real("fit/C1"), in.real("fit/C2"))).epsilon(1e-12));
  // One noisy fit: chi2 within 4 standard deviations sqrt(2 dof) of its mean dof (8 points, 3 constants).
  CHECK(in.real("fit/dof") == 5);
  CHECK(std::abs(in.real("fit/chi2") - 5) < 4 * std::sqrt(10.0));
  CHECK(in.real("fit/chi2") > 0);
  CHECK(lines(fs::path(out).replace_extension(".tsv")) == 2);
  CHECK(lines(fs::path(out).parent_path() / "fit.curve.tsv") == 51);
  // Too few distinct X, or an input that is not a scatter output: refused, no output.
  const auto out2 = scratch("fit2.h5").string();
  CHECK_THROWS_WITH(run_fit_psi0({{files[0], files[1]}, 50}, out2, prov()), Catch::Contains("3 or more distinct X"));
  const auto m = write_mesh("not-scatter.h5", {});
  CHECK_THROWS_WITH(run_fit_psi0({{files[0], files[1], files[2], m}, 50}, out2, prov()),
                    Catch::Contains("not a scatter output"));
  CHECK(!fs::exists(out2));
}

// --- Rings built from the tabulated theory, with an error on every input ------------------------

namespace {
// testdata/THEORY_VALUES.md, e = 0.75: phi, eta*, P/(nT) (evaluated apart from the C++ code).
struct TableRow {
  double phi, eta_star, Z;
};
const TableRow kTable075[6] = {{0.10, 1.24279050, 1.45610425}, {0.20, 1.84411246, 2.23046875},
                               {0.30, 3.43027979, 3.60204082}, {0.40, 7.20546883, 6.18518519},
                               {0.50, 16.59641830, 11.67180044}, {0.55, 30.01493442, 19.26063631}};

// First-order propagation by central differences: sqrt(sum_i (df/dx_i s_i)^2), independent of
// any derivative written out by hand.
template <class F>
double propagate(F f, const std::vector<double>& x, const std::vector<double>& s) {
  double var = 0;
  for (std::size_t i = 0; i < x.size(); ++i) {
    const double h = 1e-6 * std::abs(x[i]);
    auto up = x, dn = x;
    up[i] += h;
    dn[i] -= h;
    const double d = (f(up) - f(dn)) / (2 * h);
    var += d * s[i] * d * s[i];
  }
  return std::sqrt(var);
}

// Relative errors of the inputs, different for each so that a term taken with the wrong weight
// shows.
struct Rel {
  double n = 0.010, phi = 0.005, Tr = 0.020, Tt = 0.025, Tz = 0.015, Tg = 0.030, P = 0.012,
         diag = 0.017, rz = 0.020, D = 0.010;
};

struct NoisyRing {
  double phi, n, Tr, Tt, Tz, Tg, P, Prr, Ptt, Pzz, D, srz;
};

// Six rings (dr = 2.2, R_tar = 11) at the table's phi; e = 0.75 and mu as given. With mu = 0 the
// stresses come from the table; otherwise from the typed formulas at e_bar typed here.
std::vector<NoisyRing> noisy_rings(double mu, double yield) {
  const double ee = mu == 0 ? 0.75 : 0.75 - kPi / 2 * mu + 4.5 * mu * mu;
  std::vector<NoisyRing> r;
  for (std::size_t i = 0; i < 6; ++i) {
    NoisyRing g{};
    g.phi = kTable075[i].phi;
    g.n = 6 * g.phi / kPi;
    g.Tr = 0.010 + 0.002 * static_cast<double>(i);
    g.Tt = 0.008 + 0.001 * static_cast<double>(i);
    g.Tz = 0.012;
    g.Tg = (g.Tr + g.Tt + g.Tz) / 3;
    const double Z = mu == 0 ? kTable075[i].Z : Z_typed(g.phi, ee);
    const double es = mu == 0 ? kTable075[i].eta_star : eta_star_typed(g.phi, ee);
    g.Prr = g.n * g.Tr * Z;
    g.Ptt = g.n * g.Tt * Z;
    g.Pzz = g.n * g.Tz * Z;
    g.P = (g.Prr + g.Ptt + g.Pzz) / 3;
    g.D = -0.02 - 0.01 * static_cast<double>(i);
    g.srz = yield - es * eta0_typed(g.Tg) * g.D;
    r.push_back(g);
  }
  return r;
}

std::string write_noisy_mesh(const std::string& name, double mu, double yield, const Rel& q = {}) {
  const auto path = scratch(name).string();
  const auto rings = noisy_rings(mu, yield);
  gj::io::OutputFile out(path, {"meshstats", "meshstats --test"});
  const std::size_t k = rings.size();
  std::vector<double> edges;
  for (std::size_t i = 0; i <= k; ++i) edges.push_back(2.2 * static_cast<double>(i));
  std::vector<double> sigma(9 * k, 0.0), sigma_sem(9 * k, 0.0);
  for (std::size_t i = 0; i < k; ++i) {
    const auto& g = rings[i];
    sigma[9 * i + 0] = g.Prr;
    sigma[9 * i + 4] = g.Ptt;
    sigma[9 * i + 8] = g.Pzz;
    sigma[9 * i + 2] = g.srz;
    sigma[9 * i + 6] = 1.1 * g.srz;
    for (int a : {0, 4, 8}) sigma_sem[9 * i + static_cast<std::size_t>(a)] = q.diag * sigma[9 * i + static_cast<std::size_t>(a)];
    sigma_sem[9 * i + 2] = q.rz * std::abs(g.srz);
    sigma_sem[9 * i + 6] = q.rz * std::abs(sigma[9 * i + 6]);
  }
  auto put = [&](const std::string& nm, double NoisyRing::*field, double rel) {
    std::vector<double> v, s;
    for (const auto& g : rings) {
      v.push_back(g.*field);
      s.push_back(rel * std::abs(g.*field));
    }
    gj::h5::write_dataset(out.root(), "fields/" + nm, v.data(), {k});
    gj::h5::write_dataset(out.root(), "fields/" + nm + "_sem", s.data(), {k});
  };
  gj::h5::write_dataset(out.root(), "mesh/r_edges", edges.data(), {edges.size()});
  const std::vector<double> z = {0, 5};
  gj::h5::write_dataset(out.root(), "mesh/z_edges", z.data(), {2});
  put("n", &NoisyRing::n, q.n);
  put("phi", &NoisyRing::phi, q.phi);
  put("T_r", &NoisyRing::Tr, q.Tr);
  put("T_theta", &NoisyRing::Tt, q.Tt);
  put("T_z", &NoisyRing::Tz, q.Tz);
  put("T_g", &NoisyRing::Tg, q.Tg);
  put("P", &NoisyRing::P, q.P);
  put("D_rz", &NoisyRing::D, q.D);
  gj::h5::write_dataset(out.root(), "fields/sigma", sigma.data(), {k, 3, 3});
  gj::h5::write_dataset(out.root(), "fields/sigma_sem", sigma_sem.data(), {k, 3, 3});
  gj::Parameters run;
  run.set("e", 0.75);
  run.set("mu", mu);
  gj::h5::Handle g = gj::h5::require_group(out.root(), "parameters/demrun");
  gj::h5::write_attrs(g, run);
  gj::Parameters wall;
  wall.set("diameter", 22.0);
  gj::h5::Handle gw = gj::h5::require_group(out.root(), "parameters/wallgen");
  gj::h5::write_attrs(gw, wall);
  out.write_parameters({});
  out.commit();
  return path;
}
}  // namespace

TEST_CASE("the typed theory formulas of the test reproduce testdata/THEORY_VALUES.md", "[fitkin]") {
  // So that the values they give below, where the table has no row, come from outside the code.
  for (const auto& row : kTable075) {
    INFO("phi = " << row.phi);
    CHECK(eta_star_typed(row.phi, 0.75) == Approx(row.eta_star).epsilon(1e-8));
    CHECK(Z_typed(row.phi, 0.75) == Approx(row.Z).epsilon(1e-8));
  }
  CHECK(eta_star_typed(0.5, 0.75 - kPi / 2 * 0.2 + 4.5 * 0.04) == Approx(14.6277779).epsilon(1e-8));
}

TEST_CASE("fitkin eos: Z against the tabulated theory, errors from every input propagated",
          "[fitkin]") {
  const Rel q;
  for (const double mu : {0.0, 0.2}) {
    INFO("mu = " << mu);
    const auto m = write_noisy_mesh("eos-noisy.h5", mu, 0.0);
    const auto out = scratch("eos-noisy-out.h5").string();
    run_eos(mesh_spec({m}), out, prov());
    const gj::io::InputFile in(out);
    const auto rings = noisy_rings(mu, 0.0);
    const auto Z = in.reals("eos/Z", {6}), Zt = in.reals("eos/Z_theory", {6}), Zs = in.reals("eos/Z_sem", {6});
    const auto ee = in.reals("eos/e_eff", {6});
    const char* lab[3] = {"Z_r", "Z_theta", "Z_z"};
    for (std::size_t i = 0; i < 6; ++i) {
      INFO("ring " << i);
      const auto& g = rings[i];
      const double want = mu == 0 ? kTable075[i].Z : Z_typed(g.phi, 0.6158407346410207);
      CHECK(ee[i] == Approx(mu == 0 ? 0.75 : 0.6158407).epsilon(1e-7));
      CHECK(Z[i] == Approx(want).epsilon(1e-8));
      CHECK(Zt[i] == Approx(want).epsilon(1e-8));
      const auto ratio = [](const std::vector<double>& x) { return x[0] / (x[1] * x[2]); };
      CHECK(Zs[i] == Approx(propagate(ratio, {g.P, g.n, g.Tg}, {q.P * g.P, q.n * g.n, q.Tg * g.Tg}))
                         .epsilon(1e-6));
      const double Pa[3] = {g.Prr, g.Ptt, g.Pzz}, Ta[3] = {g.Tr, g.Tt, g.Tz}, rT[3] = {q.Tr, q.Tt, q.Tz};
      for (std::size_t a = 0; a < 3; ++a) {
        INFO(lab[a]);
        CHECK(in.reals(fmt::format("eos/{}", lab[a]), {6})[i] == Approx(want).epsilon(1e-8));
        CHECK(in.reals(fmt::format("eos/{}_sem", lab[a]), {6})[i] ==
              Approx(propagate(ratio, {Pa[a], g.n, Ta[a]}, {q.diag * Pa[a], q.n * g.n, rT[a] * Ta[a]}))
                  .epsilon(1e-6));
      }
    }
  }
}

TEST_CASE("fitkin viscosity: eta* against the tabulated theory, errors on sigma, D and T", "[fitkin]") {
  const Rel q;
  for (const double mu : {0.0, 0.2}) {
    INFO("mu = " << mu);
    const auto m = write_noisy_mesh("visc-noisy.h5", mu, 0.0);
    const auto out = scratch("visc-noisy-out.h5").string();
    run_viscosity(mesh_spec({m}), out, prov());
    const gj::io::InputFile in(out);
    const auto rings = noisy_rings(mu, 0.0);
    REQUIRE(in.reals("viscosity/ring", {0}) == std::vector<double>{1, 2, 3, 4});
    const auto es = in.reals("viscosity/eta_star_study", {4});
    const auto ess = in.reals("viscosity/eta_star_study_sem", {4});
    const auto en = in.reals("viscosity/eta_star_newtonian", {4});
    const auto ens = in.reals("viscosity/eta_star_newtonian_sem", {4});
    const auto et = in.reals("viscosity/eta_star_theory", {4});
    for (std::size_t j = 0; j < 4; ++j) {
      const std::size_t i = j + 1;
      INFO("ring " << i);
      const auto& g = rings[i];
      const double want = mu == 0 ? kTable075[i].eta_star : eta_star_typed(g.phi, 0.6158407346410207);
      CHECK(es[j] == Approx(want).epsilon(1e-8));
      CHECK(et[j] == Approx(want).epsilon(1e-8));
      CHECK(en[j] == Approx(want / 2).epsilon(1e-8));
      // eta* = -sigma_rz / (D_rz eta_0(T_g)), as a function of its measured inputs.
      const auto f = [](const std::vector<double>& x) { return -x[0] / (x[1] * eta0_typed(x[2])); };
      const double want_sem = propagate(f, {g.srz, g.D, g.Tg}, {q.rz * std::abs(g.srz), q.D * std::abs(g.D), q.Tg * g.Tg});
      CHECK(ess[j] == Approx(want_sem).epsilon(1e-6));
      CHECK(ens[j] == Approx(want_sem / 2).epsilon(1e-6));
    }
    if (mu != 0) CHECK(et[3] == Approx(14.6277779).epsilon(1e-8));  // phi = 0.5 at e_bar(0.75, 0.2)
  }
}

TEST_CASE("fitkin yield: sigma_Y and its error from sigma, D, T and phi", "[fitkin]") {
  const Rel q;
  const double Y = 0.0123;
  const auto m = write_noisy_mesh("yield-noisy.h5", 0.0, Y);
  const auto out = scratch("yield-noisy-out.h5").string();
  run_yield(mesh_spec({m}), out, prov());
  const gj::io::InputFile in(out);
  const auto rings = noisy_rings(0.0, Y);
  const auto sy = in.reals("yield/sigma_Y", {6}), se = in.reals("yield/sigma_Y_sem", {6});
  for (std::size_t i = 0; i < 6; ++i) {
    INFO("ring " << i);
    const auto& g = rings[i];
    CHECK(sy[i] == Approx(Y).epsilon(1e-7));
    // sigma_Y = sigma_rz + eta_0(T_g) eta*(phi) D_rz with the typed eta*.
    const auto f = [](const std::vector<double>& x) { return x[0] + eta0_typed(x[2]) * eta_star_typed(x[3], 0.75) * x[1]; };
    const double want = propagate(f, {g.srz, g.D, g.Tg, g.phi},
                                  {q.rz * std::abs(g.srz), q.D * std::abs(g.D), q.Tg * g.Tg, q.phi * g.phi});
    CHECK(se[i] == Approx(want).epsilon(1e-5));
  }
}
