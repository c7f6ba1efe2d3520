// scatter (lib/analysis/scatter.hpp) on synthetic trajectories written with lib/io:
// known cone angles and azimuthal anisotropies are recovered, errors over seeds, time windows,
// and refused inputs.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>
#include <fstream>

#include <sys/wait.h>
#include <unistd.h>

#include "analysis/scatter.hpp"
#include "core/error.hpp"
#include "core/random.hpp"
#include "io/h5md.hpp"

namespace fs = std::filesystem;
using namespace gj::analysis;

namespace {
constexpr double kPi = 3.14159265358979323846;

fs::path scratch(const std::string& name) {
  const fs::path dir = fs::temp_directory_path() / ("granjet-test-scatter-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const fs::path p = dir / name;
  fs::remove(p);
  return p;
}

struct Grain {
  double t, psi, phi;  // scattering time, polar angle of v from -z, azimuth of v from y
};

struct Scene {
  std::int64_t seed = 1;
  double mu = 0.2;
  bool elliptic = false;
  bool scattered = true;
};

// A demrun-like trajectory: /parameters/{jetgen,wallgen,demrun} and /scattered, grains at
// r = R_tar + 5 along their horizontal velocity (so v_r = |v| sin psi), speed 0.8.
std::string write_traj(const std::string& name, const std::vector<Grain>& grains, const Scene& sc = {}) {
  const auto path = scratch(name).string();
  gj::io::OutputFile out(path, {"demrun", "demrun --test"});
  gj::Parameters jet, wall, run;
  if (sc.elliptic) {
    jet.set("area", 16.0);
    jet.set("aspect", 2.0);
    jet.set("equivalent_diameter", 2 * std::sqrt(16.0 / kPi));
    jet.set("eccentricity", 0.6);
  } else {
    jet.set("diameter", 4.5);
    jet.set("equivalent_diameter", 4.5);
    jet.set("eccentricity", 0.0);
  }
  jet.set("fill", 0.9);
  jet.set("speed", 1.0);
  jet.set("seed", sc.seed);
  jet.set("command_line", "jetgen --seed " + std::to_string(sc.seed));
  wall.set("diameter", 9.0);
  wall.set("spacing", 1.0);
  run.set("kn", 498.0);
  run.set("eta_n", 2.88);
  run.set("mu", sc.mu);
  run.set("e", 0.75);
  run.set("dt", 0.002);
  run.set("integrator", "ab2");
  gj::h5::Handle gj_ = gj::h5::require_group(out.root(), "parameters/jetgen");
  gj::h5::write_attrs(gj_, jet);
  gj::h5::Handle gw = gj::h5::require_group(out.root(), "parameters/wallgen");
  gj::h5::write_attrs(gw, wall);
  out.write_parameters(run);
  if (sc.scattered) {
    const auto n = grains.size();
    std::vector<std::int64_t> id(n);
    std::vector<double> t(n), x(3 * n), v(3 * n);
    const double R = 4.5 + 5, speed = 0.8;
    for (std::size_t i = 0; i < n; ++i) {
      const auto& g = grains[i];
      id[i] = static_cast<std::int64_t>(i);
      t[i] = g.t;
      x[3 * i] = R * std::sin(g.phi);
      x[3 * i + 1] = R * std::cos(g.phi);
      x[3 * i + 2] = 0.7;
      v[3 * i] = speed * std::sin(g.psi) * std::sin(g.phi);
      v[3 * i + 1] = speed * std::sin(g.psi) * std::cos(g.phi);
      v[3 * i + 2] = -speed * std::cos(g.psi);
    }
    gj::h5::write_dataset(out.root(), "scattered/id", id.data(), {n}, {gj::h5::Storage::i64, true});
    gj::h5::write_dataset(out.root(), "scattered/time", t.data(), {n});
    gj::h5::write_dataset(out.root(), "scattered/position", x.data(), {n, 3});
    gj::h5::write_dataset(out.root(), "scattered/velocity", v.data(), {n, 3});
  }
  out.commit();
  return path;
}

// N grains with psi uniform in [psi_lo, psi_hi] and phi drawn from 1 + 2 v2 cos 2 phi.
std::vector<Grain> draw(gj::Rng& rng, int n, double psi_lo, double psi_hi, double v2,
                        double t_lo = 10, double t_hi = 100) {
  std::vector<Grain> g;
  while (static_cast<int>(g.size()) < n) {
    const double phi = -kPi + 2 * kPi * rng.uniform();
    if (rng.uniform() * (1 + 2 * std::abs(v2)) > 1 + 2 * v2 * std::cos(2 * phi)) continue;
    g.push_back({t_lo + (t_hi - t_lo) * rng.uniform(), psi_lo + (psi_hi - psi_lo) * rng.uniform(), phi});
  }
  return g;
}

gj::io::Provenance prov() { return {"scatter", "scatter --test"}; }

ScatterSpec spec_of(std::vector<std::string> in) {
  ScatterSpec s;
  s.inputs = std::move(in);
  return s;
}
}  // namespace

TEST_CASE("single-grain geometry: radial velocity, psi, phi from the y axis", "[scatter]") {
  // Position at azimuth 90 deg from x (on +y), velocity along +x: tangential, v_r = 0.
  CHECK(radial_velocity({0, 3, 1}, {1, 0, -1}) == Approx(0).margin(1e-15));
  CHECK(radial_velocity({0, 3, 1}, {0, 2, -1}) == Approx(2));
  CHECK(radial_velocity({3, 3, 0}, {1, 1, 0}) == Approx(std::sqrt(2.0)));
  CHECK(radial_velocity({0, 0, -6}, {0.3, 0.4, -1}) == Approx(0.5));  // on the axis
  CHECK(scattering_angle({0, 0, -2}) == Approx(0).margin(1e-15));
  CHECK(scattering_angle({1, 0, 0}) == Approx(kPi / 2));
  CHECK(scattering_angle({0, 1, 1}) == Approx(3 * kPi / 4));
  CHECK(velocity_azimuth({0, 1, 0}) == Approx(0).margin(1e-15));  // along y: phi = 0
  CHECK(velocity_azimuth({1, 0, 0}) == Approx(kPi / 2));
  CHECK(std::abs(velocity_azimuth({0, -1, 0})) == Approx(kPi));
}

TEST_CASE("scatter recovers a fixed cone angle and its histogram", "[scatter]") {
  gj::Rng rng(gj::derive_seed(5, "test/scatter/cone"));
  auto g = draw(rng, 2000, 1.1, 1.1, 0.0);
  const auto a = write_traj("cone.h5", g);
  const auto out = scratch("cone-out.h5").string();
  ScatterSpec s = spec_of({a});
  s.bins = 10;
  run_scatter(s, out, prov());
  const gj::io::InputFile in(out);
  CHECK(in.real("scatter/psi0") == Approx(1.1).epsilon(1e-12));
  CHECK(in.real("scatter/psi0_sem") == 0.0);  // one seed
  CHECK(in.real("scatter/psi_mean") == Approx(1.1).epsilon(1e-12));
  const auto psi = in.reals("scatter/psi", {2000});
  CHECK(psi[17] == Approx(1.1).epsilon(1e-12));
  CHECK(in.integers("scatter/counts", {1}) == std::vector<std::int64_t>{2000});
  const auto hist = in.integers("scatter/psi_hist", {10});
  CHECK(hist[3] == 2000);  // 1.1 lies in [0.3 pi, 0.4 pi)
  const auto vn = in.reals("scatter/v_n", {5});
  CHECK(vn[0] == Approx(1.0));
  CHECK(in.real("scatter/X") == Approx(2.0));
  CHECK(in.real("scatter/eps") == 0.0);
  // The TSV beside it: one header row and one row, tab-separated.
  std::ifstream tsv(fs::path(out).replace_extension(".tsv"));
  REQUIRE(tsv);
  std::string head, row, extra;
  std::getline(tsv, head);
  std::getline(tsv, row);
  CHECK(!std::getline(tsv, extra));
  CHECK(head.rfind("X\teps\t", 0) == 0);
  CHECK(std::count(head.begin(), head.end(), '\t') == std::count(row.begin(), row.end(), '\t'));
}

TEST_CASE("psi0 is the direction of the mean momentum, not the mean angle", "[scatter]") {
  // Half the grains at 0.4, half at 1.4 (all with the same speed): psi0 = atan2(<sin>, <cos>).
  std::vector<Grain> g;
  for (int i = 0; i < 500; ++i) g.push_back({20, i % 2 ? 0.4 : 1.4, 2 * kPi * i / 500 - kPi});
  const auto a = write_traj("two.h5", g);
  const auto out = scratch("two-out.h5").string();
  run_scatter(spec_of({a}), out, prov());
  const gj::io::InputFile in(out);
  const double want = std::atan2(std::sin(0.4) + std::sin(1.4), std::cos(0.4) + std::cos(1.4));
  CHECK(in.real("scatter/psi0") == Approx(want).epsilon(1e-12));
  CHECK(in.real("scatter/psi_mean") == Approx(0.9).epsilon(1e-12));
}

TEST_CASE("scatter recovers v_2 of 1 + 2 v2 cos 2 phi, an isotropic jet gives v_2 = 0", "[scatter]") {
  for (const double v2 : {0.15, 0.0}) {
    INFO("v2 = " << v2);
    gj::Rng rng(gj::derive_seed(7, v2 ? "test/scatter/v2" : "test/scatter/iso"));
    std::vector<std::string> files;
    for (int s = 0; s < 4; ++s) {
      Scene sc;
      sc.seed = 11 + s;
      sc.elliptic = true;
      files.push_back(write_traj(fmt::format("v2-{}-{}.h5", v2, s), draw(rng, 5000, 0.8, 1.6, v2), sc));
    }
    const auto out = scratch("v2-out.h5").string();
    run_scatter(spec_of(files), out, prov());
    const gj::io::InputFile in(out);
    const auto vn = in.reals("scatter/v_n", {5});
    const auto sem = in.reals("scatter/v_n_sem", {5});
    const auto sem_g = in.reals("scatter/v_n_sem_grains", {5});
    CHECK(vn[0] == Approx(1.0));
    CHECK(sem[0] == Approx(0).margin(1e-14));
    CHECK(sem[2] > 0);  // four seeds: a non-zero error over seeds
    // Grain-level error of 20000 grains: sqrt(<cos^2 2 phi>/N) ~ 0.005.
    CHECK(sem_g[2] == Approx(std::sqrt(0.5 / 20000)).epsilon(0.1));
    CHECK(std::abs(vn[2] - v2) < 3.5 * sem_g[2]);
    CHECK(std::abs(vn[2] - v2) < 4 * sem[2]);
    CHECK(std::abs(vn[1]) < 3.5 * sem_g[1]);
    CHECK(std::abs(vn[4]) < 3.5 * sem_g[4]);
    CHECK(in.real("scatter/psi0_sem") > 0);
    CHECK(in.integers("scatter/counts", {4}) == std::vector<std::int64_t>(4, 5000));
    CHECK(in.real("scatter/eps") == Approx(0.6));
    CHECK(in.real("scatter/X") == Approx(9.0 / (2 * std::sqrt(16.0 / kPi))));
    // dN/dphi is a density over [-pi, pi] and follows (1/2pi)(1 + 2 v2 cos 2 phi).
    const auto d = in.reals("scatter/dN_dphi", {36});
    double integral = 0;
    for (double x : d) integral += x * 2 * kPi / 36;
    CHECK(integral == Approx(1.0));
    CHECK(d[18] * 2 * kPi == Approx(1 + 2 * v2).margin(0.06));  // phi ~ 0: maximum
  }
}

TEST_CASE("the time window (--tmin, --tmax) selects grains by their scattering time", "[scatter]") {
  gj::Rng rng(gj::derive_seed(3, "test/scatter/window"));
  auto early = draw(rng, 300, 0.5, 0.5, 0.0, 10, 40);
  auto late = draw(rng, 200, 1.3, 1.3, 0.0, 60, 90);
  early.insert(early.end(), late.begin(), late.end());
  const auto a = write_traj("window.h5", early);
  const auto out = scratch("window-out.h5").string();
  ScatterSpec s = spec_of({a});
  s.tmin = 50;
  run_scatter(s, out, prov());
  CHECK(gj::io::InputFile(out).real("scatter/psi0") == Approx(1.3));
  CHECK(gj::io::InputFile(out).integers("scatter/counts", {1})[0] == 200);
  s.tmin.reset();
  s.tmax = 50;
  fs::remove(out);
  run_scatter(s, out, prov());
  CHECK(gj::io::InputFile(out).real("scatter/psi0") == Approx(0.5));
  CHECK(gj::io::InputFile(out).integers("scatter/counts", {1})[0] == 300);
  // An empty window: refused, no output.
  fs::remove(out);
  s.tmin = 41;
  s.tmax = 59;
  CHECK_THROWS_WITH(run_scatter(s, out, prov()), Catch::Contains("no grain scattered in the window"));
  CHECK(!fs::exists(out));
  s.tmin = 60;
  s.tmax = 50;
  CHECK_THROWS_AS(run_scatter(s, out, prov()), gj::InputError);
  CHECK(!fs::exists(out));
}

TEST_CASE("scatter refuses mixed scenes, missing records and repeated files", "[scatter]") {
  gj::Rng rng(gj::derive_seed(9, "test/scatter/refuse"));
  const auto g = draw(rng, 100, 1.0, 1.2, 0.0);
  Scene s1, s2, other, none;
  s2.seed = 2;
  other.seed = 3;
  other.mu = 0.0;
  none.scattered = false;
  const auto a = write_traj("r-a.h5", g, s1), b = write_traj("r-b.h5", g, s2);
  const auto c = write_traj("r-c.h5", g, other), d = write_traj("r-d.h5", g, none);
  const auto e = write_traj("r-e.h5", {}, s2);
  const auto out = scratch("r-out.h5").string();
  run_scatter(spec_of({a, b}), out, prov());  // seeds differ: one scene
  CHECK(fs::exists(out));
  fs::remove(out);
  fs::remove(fs::path(out).replace_extension(".tsv"));
  CHECK_THROWS_WITH(run_scatter(spec_of({a, c}), out, prov()),
                    Catch::Contains("not the same scene") && Catch::Contains("demrun mu"));
  CHECK_THROWS_WITH(run_scatter(spec_of({d}), out, prov()), Catch::Contains("no /scattered"));
  CHECK_THROWS_WITH(run_scatter(spec_of({e}), out, prov()), Catch::Contains("/scattered is empty"));
  CHECK_THROWS_WITH(run_scatter(spec_of({a, a}), out, prov()), Catch::Contains("given twice"));
  CHECK(!fs::exists(out));
  CHECK(!fs::exists(fs::path(out).replace_extension(".tsv")));
}

// ---- candidate definitions of psi0 (--select, --min-psi, --estimator) ----

namespace {
// n grains: a share f0 straight through (psi = 0), the rest in a cone at psi_c; azimuths spread
// evenly so that every grain's v_r = |v| sin psi.
std::vector<Grain> through_and_cone(int n, double f0, double psi_c) {
  std::vector<Grain> g;
  const int n0 = static_cast<int>(std::lround(f0 * n));
  for (int i = 0; i < n; ++i) g.push_back({20, i < n0 ? 0.0 : psi_c, 2 * kPi * (i + 0.5) / n - kPi});
  return g;
}
// atan2 of the mean momentum of that mixture (all grains with the same speed).
double mixed_psi0(double f0, double psi_c) {
  return std::atan2((1 - f0) * std::sin(psi_c), f0 + (1 - f0) * std::cos(psi_c));
}
double cand(const gj::io::InputFile& in, const std::string& name) {
  return in.real("scatter/candidates/" + name);
}
}  // namespace

TEST_CASE("psi_peak follows a cone continuously and not by bins and psi_median", "[scatter][psi0]") {
  const double bin = kPi / 36;
  // A point cone moved by a tenth of a bin at a time: the peak stays on it (a bin jump would be
  // an error of up to bin/2 = 0.044).
  for (double c = 0.6; c < 0.6 + 2 * bin; c += bin / 10) {
    INFO("cone at " << c);
    const std::vector<double> psi(300, c);
    CHECK(psi_peak(psi, 36, false) == Approx(c).margin(1e-3));
    CHECK(psi_median(psi) == Approx(c).margin(1e-15));
  }
  // Thrown back: a cone at 2.0 rad is reported at 2.0, not folded to pi - 2.0.
  CHECK(psi_peak(std::vector<double>(100, 2.0), 36, false) == Approx(2.0).margin(1e-3));
  CHECK(psi_peak(std::vector<double>(100, 2.0), 36, true) == Approx(2.0).margin(5e-3));
  // A spike at psi = 0 (undeflected grains) peaks at 0: the kernel is reflected at the end.
  CHECK(psi_peak(std::vector<double>(100, 0.0), 36, false) == Approx(0).margin(1e-12));
  CHECK(psi_peak(std::vector<double>(100, 0.0), 36, true) == Approx(0).margin(1e-12));
  // A broad bump: psi = 1.2 + 0.15 * (sum of two uniforms - 1), a triangle peaking at 1.2.
  gj::Rng rng(gj::derive_seed(4, "test/scatter/peak-triangle"));
  std::vector<double> tri;
  for (int i = 0; i < 200000; ++i) tri.push_back(1.2 + 0.15 * (rng.uniform() + rng.uniform() - 1));
  CHECK(psi_peak(tri, 36, false) == Approx(1.2).margin(0.01));
  CHECK(psi_median(tri) == Approx(1.2).margin(0.002));
  CHECK(psi_median({0.0, 0.0, 0.0, 1.0, 1.0}) == 0.0);
  CHECK(psi_median({0.0, 1.0, 3.0, 2.0}) == 1.5);
  CHECK(std::isnan(psi_median({})));
  CHECK(std::isnan(psi_peak({}, 36, false)));
}

TEST_CASE("undeflected grains: the mean over all mixes them in and deflected or peak give the cone",
          "[scatter][psi0]") {
  const double f0 = 0.25, psi_c = 1.1;
  const auto a = write_traj("mix.h5", through_and_cone(2000, f0, psi_c));
  const auto out = scratch("mix-out.h5").string();
  run_scatter(spec_of({a}), out, prov());  // the default: mean over all grains
  {
    const gj::io::InputFile in(out);
    CHECK(in.real("scatter/psi0") == Approx(mixed_psi0(f0, psi_c)).epsilon(1e-12));
    CHECK(cand(in, "psi0_mean_all") == Approx(mixed_psi0(f0, psi_c)).epsilon(1e-12));
    CHECK(cand(in, "psi0_mean_deflected") == Approx(psi_c).epsilon(1e-12));
    CHECK(cand(in, "psi0_peak_deflected") == Approx(psi_c).margin(1e-3));
    CHECK(cand(in, "psi0_peak_all") == Approx(psi_c).margin(1e-3));  // 75 % in the cone
    CHECK(cand(in, "psi0_peak_omega_deflected") == Approx(psi_c).margin(5e-3));
    CHECK(cand(in, "psi0_peak_omega_all") == Approx(0).margin(0.01));  // 1/sin psi: the spike wins
    CHECK(cand(in, "psi0_median_all") == Approx(psi_c).epsilon(1e-12));
    CHECK(cand(in, "psi0_median_deflected") == Approx(psi_c).epsilon(1e-12));
    CHECK(cand(in, "kept_fraction") == Approx(1 - f0).epsilon(1e-12));
    CHECK(in.integers("scatter/candidates/kept_counts", {1})[0] == 1500);
    const auto par = in.parameters("scatter");
    CHECK(par.text("select") == "all");
    CHECK(par.text("estimator") == "mean");
    CHECK(par.real("min_psi") == kDefaultMinPsi);
  }
  fs::remove(out);
  ScatterSpec s = spec_of({a});
  s.choice.select = "deflected";
  run_scatter(s, out, prov());
  CHECK(gj::io::InputFile(out).real("scatter/psi0") == Approx(psi_c).epsilon(1e-12));
  fs::remove(out);
  s.choice.estimator = "peak";
  run_scatter(s, out, prov());
  {
    const gj::io::InputFile in(out);
    CHECK(in.real("scatter/psi0") == Approx(psi_c).margin(1e-3));
    CHECK(in.real("scatter/psi0") == cand(in, "psi0_peak_deflected"));
    CHECK(in.real("scatter/psi0_sem_grains") == cand(in, "psi0_peak_deflected_sem_grains"));
    CHECK(in.parameters("scatter").text("select") == "deflected");
    CHECK(in.parameters("scatter").text("estimator") == "peak");
  }
  // More than half straight through: the median over all and the peak over all go to 0, the
  // deflected ones stay on the cone.
  fs::remove(out);
  const auto b = write_traj("mix-most.h5", through_and_cone(1000, 0.6, psi_c));
  run_scatter(spec_of({b}), out, prov());
  {
    const gj::io::InputFile in(out);
    CHECK(cand(in, "psi0_median_all") == 0.0);
    CHECK(cand(in, "psi0_peak_all") == Approx(0).margin(1e-12));
    CHECK(cand(in, "psi0_median_deflected") == Approx(psi_c).epsilon(1e-12));
    CHECK(cand(in, "psi0_peak_deflected") == Approx(psi_c).margin(1e-3));
    CHECK(cand(in, "kept_fraction") == Approx(0.4).epsilon(1e-12));
  }
}

TEST_CASE("the deflected peaks are searched above min_psi: a broad bump beside a spike at 0",
          "[scatter][psi0]") {
  // 30 % straight through, 70 % in a Gaussian bump at 1.0 of width 0.3.
  gj::Rng rng(gj::derive_seed(6, "test/scatter/bump"));
  std::vector<Grain> g;
  const int n = 40000;
  for (int i = 0; i < n; ++i) {
    double psi = 0;
    if (i >= 3 * n / 10) {
      do {
        const double u = 1 - rng.uniform(), v = rng.uniform();
        psi = 1.0 + 0.3 * std::sqrt(-2 * std::log(u)) * std::cos(2 * kPi * v);
      } while (!(psi > 0.1 && psi < kPi));
    }
    g.push_back({20, psi, 2 * kPi * (i + 0.5) / n - kPi});
  }
  const auto a = write_traj("bump.h5", g);
  const auto out = scratch("bump-out.h5").string();
  run_scatter(spec_of({a}), out, prov());
  const gj::io::InputFile in(out);
  // The kernel widens the bump to s^2 = 0.3^2 + (pi/36)^2; the maximum of dN/dOmega of a Gaussian
  // over sin psi solves (1 - psi)/s^2 = cot psi (bisection).
  const double s2 = 0.09 + std::pow(kPi / 36, 2);
  double lo = 0.5, hi = 1.0;
  for (int k = 0; k < 60; ++k) {
    const double mid = 0.5 * (lo + hi);
    ((1 - mid) / s2 - 1 / std::tan(mid) > 0 ? lo : hi) = mid;
  }
  CHECK(cand(in, "psi0_peak_omega_deflected") == Approx(lo).margin(0.03));
  CHECK(cand(in, "psi0_peak_deflected") == Approx(1.0).margin(0.03));
  CHECK(cand(in, "psi0_peak_all") == Approx(0).margin(1e-12));  // the spike
  CHECK(cand(in, "psi0_peak_omega_all") == Approx(0).margin(1e-12));
  CHECK(cand(in, "psi0_median_deflected") == Approx(1.0).margin(0.01));
  CHECK(cand(in, "psi0_peak_omega_deflected_sem_grains") > 0);
  CHECK(cand(in, "psi0_peak_omega_deflected_sem_grains") < 0.03);
  // psi_peak itself: never below lo.
  CHECK(psi_peak({0.0, 0.0, 0.0, 0.5}, 36, true, 0.4) >= 0.4);
}

TEST_CASE("thrown back: psi0 > pi/2 is reported as such also when <-v_z> < 0", "[scatter][psi0]") {
  const auto a = write_traj("back.h5", through_and_cone(600, 0.0, 2.0));
  const auto out = scratch("back-out.h5").string();
  run_scatter(spec_of({a}), out, prov());
  {
    const gj::io::InputFile in(out);
    CHECK(in.real("scatter/psi0") == Approx(2.0).epsilon(1e-12));
    for (const auto* sel : {"all", "deflected"}) {
      INFO(sel);
      CHECK(cand(in, fmt::format("psi0_mean_{}", sel)) == Approx(2.0).epsilon(1e-12));
      CHECK(cand(in, fmt::format("psi0_peak_{}", sel)) == Approx(2.0).margin(1e-3));
      CHECK(cand(in, fmt::format("psi0_peak_omega_{}", sel)) == Approx(2.0).margin(5e-3));
      CHECK(cand(in, fmt::format("psi0_median_{}", sel)) == Approx(2.0).epsilon(1e-12));
    }
  }
  // 30 % straight through, 70 % thrown back at 2.5: <-v_z> = 0.3 + 0.7 cos 2.5 < 0.
  const double f0 = 0.3, psi_c = 2.5;
  REQUIRE(f0 + (1 - f0) * std::cos(psi_c) < 0);
  fs::remove(out);
  const auto b = write_traj("back-mix.h5", through_and_cone(1000, f0, psi_c));
  run_scatter(spec_of({b}), out, prov());
  const gj::io::InputFile in(out);
  CHECK(mixed_psi0(f0, psi_c) > kPi / 2);
  CHECK(in.real("scatter/psi0") == Approx(mixed_psi0(f0, psi_c)).epsilon(1e-12));
  CHECK(cand(in, "psi0_mean_deflected") == Approx(psi_c).epsilon(1e-12));
  CHECK(cand(in, "psi0_peak_deflected") == Approx(psi_c).margin(1e-3));
}

TEST_CASE("candidates per seed and pooled with errors over seeds", "[scatter][psi0]") {
  const double psi_c = 0.9;
  const std::vector<double> f0 = {0.2, 0.4, 0.3};
  const std::vector<int> n = {500, 400, 600};
  std::vector<std::string> files;
  for (std::size_t s = 0; s < 3; ++s) {
    Scene sc;
    sc.seed = 21 + static_cast<std::int64_t>(s);
    files.push_back(write_traj(fmt::format("seeds-{}.h5", s), through_and_cone(n[s], f0[s], psi_c), sc));
  }
  const auto out = scratch("seeds-out.h5").string();
  ScatterSpec spec = spec_of(files);
  spec.choice.select = "deflected";
  spec.choice.estimator = "median";
  spec.choice.min_psi = 0.5;
  run_scatter(spec, out, prov());
  const gj::io::InputFile in(out);
  const auto kept = in.integers("scatter/candidates/kept_counts", {3});
  const auto frac = in.reals("scatter/candidates/kept_fraction_seed", {3});
  const auto mean_all = in.reals("scatter/candidates/psi0_mean_all_seed", {3});
  const auto mean_defl = in.reals("scatter/candidates/psi0_mean_deflected_seed", {3});
  double total = 0, total_kept = 0, m = 0;
  for (std::size_t s = 0; s < 3; ++s) {
    INFO("seed " << s);
    CHECK(kept[s] == std::lround((1 - f0[s]) * n[s]));
    CHECK(frac[s] == Approx(1 - f0[s]).epsilon(1e-12));
    CHECK(mean_all[s] == Approx(mixed_psi0(f0[s], psi_c)).epsilon(1e-12));
    CHECK(mean_defl[s] == Approx(psi_c).epsilon(1e-12));
    total += n[s];
    total_kept += static_cast<double>(kept[s]);
    m += frac[s] / 3;
  }
  double var = 0;
  for (double f : frac) var += (f - m) * (f - m) / 2;
  CHECK(cand(in, "kept_fraction") == Approx(total_kept / total).epsilon(1e-12));
  CHECK(cand(in, "kept_fraction_sem") == Approx(std::sqrt(var / 3)).epsilon(1e-9));
  CHECK(cand(in, "psi0_mean_all") == Approx(mixed_psi0(1 - total_kept / total, psi_c)).epsilon(1e-12));
  CHECK(cand(in, "psi0_mean_all_sem") > 0);
  CHECK(cand(in, "psi0_mean_deflected_sem") == Approx(0).margin(1e-12));
  // The chosen candidate is /scatter/psi0 with its errors and per-seed values.
  CHECK(in.real("scatter/psi0") == Approx(psi_c).epsilon(1e-12));
  CHECK(in.reals("scatter/psi0_seed", {3}) == in.reals("scatter/candidates/psi0_median_deflected_seed", {3}));
  CHECK(in.real("scatter/psi0_sem") == cand(in, "psi0_median_deflected_sem"));
  CHECK(in.parameters("scatter").real("min_psi") == 0.5);
  CHECK(in.parameters("scatter").text("estimator") == "median");
  // The default on the same seeds: psi0 is the mean over all, as before the candidates existed.
  const auto out2 = scratch("seeds-default.h5").string();
  run_scatter(spec_of(files), out2, prov());
  const gj::io::InputFile d(out2);
  CHECK(d.real("scatter/psi0") == cand(in, "psi0_mean_all"));
  CHECK(d.real("scatter/psi0_sem") == cand(in, "psi0_mean_all_sem"));
  CHECK(d.reals("scatter/psi0_seed", {3}) == mean_all);
}

TEST_CASE("scatter with --select deflected refuses a seed with no deflected grain and bad choices are refused",
          "[scatter][psi0]") {
  Scene s2;
  s2.seed = 2;
  const auto a = write_traj("none-a.h5", through_and_cone(100, 0.5, 1.0));
  const auto b = write_traj("none-b.h5", through_and_cone(100, 1.0, 1.0), s2);  // all straight
  const auto out = scratch("none-out.h5").string();
  ScatterSpec s = spec_of({a, b});
  run_scatter(s, out, prov());  // the default counts every grain
  CHECK(gj::io::InputFile(out).real("scatter/candidates/kept_fraction") == Approx(0.25));
  fs::remove(out);
  fs::remove(fs::path(out).replace_extension(".tsv"));
  // The seed that keeps no grain has NaN deflected candidates (the pooled ones are defined).
  std::vector<ScatterSample> smp(2);
  for (std::size_t k = 0; k < 2; ++k) {
    const auto g = through_and_cone(100, k ? 1.0 : 0.5, 1.0);
    smp[k].position.resize(3, 100);
    smp[k].velocity.resize(3, 100);
    for (int i = 0; i < 100; ++i) {
      const auto& q = g[static_cast<std::size_t>(i)];
      smp[k].position.col(i) << std::sin(q.phi), std::cos(q.phi), 0;
      smp[k].velocity.col(i) << std::sin(q.psi) * std::sin(q.phi), std::sin(q.psi) * std::cos(q.phi),
          -std::cos(q.psi);
    }
  }
  const ScatterResult r = analyse_scatter(smp, 36);
  CHECK(r.kept_counts == std::vector<std::int64_t>{50, 0});
  CHECK(r.chosen == "psi0_mean_all");
  CHECK(r.psi0 == r.candidate("psi0_mean_all").value);
  ScatterChoice median;
  median.estimator = "median";
  // Seed 0: 50 of 100 at 0, 50 at 1.0; seed 1: 100 at 0. Pooled: 150 of 200 at 0.
  CHECK(analyse_scatter(smp, 36, median).psi0 == 0.0);
  const auto per_seed = analyse_scatter(smp, 36, median).psi0_seed;
  REQUIRE(per_seed.size() == 2);
  CHECK(per_seed[0] == Approx(0.5).epsilon(1e-12));
  CHECK(per_seed[1] == 0.0);
  CHECK(analyse_scatter(smp, 36, median).chosen == "psi0_median_all");
  CHECK(std::isnan(r.candidate("psi0_mean_deflected").seed[1]));
  CHECK(std::isnan(r.candidate("psi0_peak_deflected").seed[1]));
  CHECK(r.candidate("psi0_mean_deflected").value == Approx(1.0).epsilon(1e-12));
  s.choice.select = "deflected";
  CHECK_THROWS_WITH(run_scatter(s, out, prov()),
                    Catch::Contains(b) && Catch::Contains("psi > --min-psi 0.1"));
  CHECK(!fs::exists(out));
  CHECK(!fs::exists(fs::path(out).replace_extension(".tsv")));
  s = spec_of({a});
  s.choice.select = "some";
  CHECK_THROWS_WITH(run_scatter(s, out, prov()), Catch::Contains("--select some"));
  s = spec_of({a});
  s.choice.estimator = "mode";
  CHECK_THROWS_WITH(run_scatter(s, out, prov()), Catch::Contains("--estimator mode"));
  for (const double bad : {-0.1, kPi, std::nan("")}) {
    s = spec_of({a});
    s.choice.min_psi = bad;
    CHECK_THROWS_WITH(run_scatter(s, out, prov()), Catch::Contains("--min-psi"));
  }
  CHECK(!fs::exists(out));
}

TEST_CASE("the scatter binary takes --select --min-psi --estimator", "[scatter][psi0][cli]") {
  const auto a = write_traj("cli-mix.h5", through_and_cone(400, 0.25, 1.1));
  const auto out = scratch("cli-out.h5").string(), err = scratch("cli-err.txt").string();
  const std::string bin = std::string(GRANJET_BIN_DIR) + "/scatter " + a;
  const std::string cmd = bin + " --select deflected --min-psi 0.2 --estimator peak -o " + out + " 2>" + err;
  CHECK(std::system(cmd.c_str()) == 0);
  {
    const gj::io::InputFile in(out);
    CHECK(in.real("scatter/psi0") == Approx(1.1).margin(1e-3));
    CHECK(in.parameters("scatter").text("select") == "deflected");
    CHECK(in.parameters("scatter").text("estimator") == "peak");
    CHECK(in.parameters("scatter").real("min_psi") == 0.2);
  }
  for (const std::string bad : {" --select most", " --estimator mode"}) {
    INFO(bad);
    fs::remove(out);
    const std::string c = bin + bad + " -o " + out + " 2>" + err;
    const int status = std::system(c.c_str());
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 1);  // an invalid option value, as for every tool
    CHECK(!fs::exists(out));
    std::ifstream in(err);
    std::string line, rest;
    std::getline(in, line);
    CHECK(line.rfind("scatter: ", 0) == 0);
    CHECK(!std::getline(in, rest));
  }
}

namespace {
// One seed of grains given by their velocities, at positions of random azimuth and radius
// (the radial direction is the position's, not the velocity's).
struct Drawn {
  ScatterSample smp;
  std::vector<double> ur, uz, psi;  // u_r = v . x_perp/|x_perp|, u_z = -v_z, psi from the definition
};
Drawn thrown(gj::Rng& rng, int n, double f_through, double psi_c, double spread) {
  Drawn d;
  d.smp.position.resize(3, n);
  d.smp.velocity.resize(3, n);
  for (int i = 0; i < n; ++i) {
    const bool through = rng.uniform() < f_through;
    const double psi = through ? 0.0 : psi_c + spread * (rng.uniform() - 0.5);
    const double phi = -kPi + 2 * kPi * rng.uniform(), speed = 0.5 + rng.uniform();
    // Position azimuth near the velocity's, as for grains leaving the target outwards.
    const double az = phi + 0.3 * (rng.uniform() - 0.5), R = 5 + 3 * rng.uniform();
    const double vx = speed * std::sin(psi) * std::sin(phi), vy = speed * std::sin(psi) * std::cos(phi);
    const double vz = -speed * std::cos(psi);  // psi > pi/2: v_z > 0, moving back up the jet
    d.smp.position.col(i) << R * std::sin(az), R * std::cos(az), 0.5 * rng.uniform();
    d.smp.velocity.col(i) << vx, vy, vz;
    d.ur.push_back((vx * std::sin(az) + vy * std::cos(az)));
    d.uz.push_back(-vz);
    d.psi.push_back(std::acos(-vz / std::sqrt(vx * vx + vy * vy + vz * vz)));
  }
  return d;
}
double mean_of(const std::vector<double>& x) {
  double s = 0;
  for (double v : x) s += v;
  return s / static_cast<double>(x.size());
}
// The direction of the mean momentum written out: the quadrant of (<u_z>, <u_r>) decides, so
// <u_z> < 0 (more momentum back up than down) gives an angle above pi/2.
double direction(const std::vector<double>& ur, const std::vector<double>& uz) {
  const double r = mean_of(ur), z = mean_of(uz);
  REQUIRE(r > 0);
  const double a = std::acos(z / std::hypot(r, z));  // in [0, pi], from the u_z axis towards u_r
  return a;
}
double seed_sem(const std::vector<double>& x) {
  const double m = mean_of(x);
  double v = 0;
  for (double y : x) v += (y - m) * (y - m);
  return std::sqrt(v / static_cast<double>(x.size() - 1) / static_cast<double>(x.size()));
}
}  // namespace

TEST_CASE("thrown-back grains per seed and pooled: psi0 from the mean momentum above pi/2",
          "[scatter][psi0]") {
  gj::Rng rng(gj::derive_seed(11, "test/scatter/thrown-back"));
  // Seed 0: a cone at psi = 2.0 (v_z > 0 after the impact); seed 1: 30 % straight through and
  // 70 % at 2.5, so <-v_z> < 0; seed 2: 60 % through and 40 % at 2.2, so <-v_z> > 0 and
  // psi0 < pi/2 while every deflected grain is thrown back.
  std::vector<Drawn> d = {thrown(rng, 400, 0.0, 2.0, 0.2), thrown(rng, 500, 0.3, 2.5, 0.2),
                          thrown(rng, 300, 0.6, 2.2, 0.1)};
  std::vector<ScatterSample> smp;
  std::vector<double> all_r, all_z, want_seed, defl_r, defl_z, want_defl_seed;
  for (const auto& s : d) {
    smp.push_back(s.smp);
    all_r.insert(all_r.end(), s.ur.begin(), s.ur.end());
    all_z.insert(all_z.end(), s.uz.begin(), s.uz.end());
    want_seed.push_back(direction(s.ur, s.uz));
    std::vector<double> r, z;
    for (std::size_t i = 0; i < s.psi.size(); ++i)
      if (s.psi[i] > kDefaultMinPsi) {
        r.push_back(s.ur[i]);
        z.push_back(s.uz[i]);
      }
    defl_r.insert(defl_r.end(), r.begin(), r.end());
    defl_z.insert(defl_z.end(), z.begin(), z.end());
    want_defl_seed.push_back(direction(r, z));
  }
  REQUIRE(mean_of(d[0].uz) < 0);
  REQUIRE(mean_of(d[1].uz) < 0);
  REQUIRE(mean_of(d[2].uz) > 0);
  const double want = direction(all_r, all_z);
  CHECK(want_seed[0] > kPi / 2);
  CHECK(want_seed[1] > kPi / 2);
  CHECK(want_seed[2] < kPi / 2);

  const ScatterResult r = analyse_scatter(smp, 36);
  REQUIRE(r.psi0_seed.size() == 3);
  for (std::size_t s = 0; s < 3; ++s) {
    INFO("seed " << s);
    CHECK(r.psi0_seed[s] == Approx(want_seed[s]).epsilon(1e-12));
    CHECK(r.candidate("psi0_mean_all").seed[s] == Approx(want_seed[s]).epsilon(1e-12));
    CHECK(r.candidate("psi0_mean_deflected").seed[s] == Approx(want_defl_seed[s]).epsilon(1e-12));
    CHECK(r.psi_mean_seed[s] == Approx(mean_of(d[s].psi)).epsilon(1e-12));
  }
  CHECK(r.psi0 == Approx(want).epsilon(1e-12));
  CHECK(r.psi0_sem == Approx(seed_sem(want_seed)).epsilon(1e-9));
  CHECK(r.candidate("psi0_mean_deflected").value == Approx(direction(defl_r, defl_z)).epsilon(1e-12));
  CHECK(r.candidate("psi0_mean_deflected").sem == Approx(seed_sem(want_defl_seed)).epsilon(1e-9));
  // The grain-level error by the delta method, d psi0 = (<u_z> d<u_r> - <u_r> d<u_z>) / q.
  const auto grain_sem = [](const std::vector<double>& ur, const std::vector<double>& uz) {
    const double n = static_cast<double>(ur.size()), mr = mean_of(ur), mz = mean_of(uz);
    double vrr = 0, vzz = 0, vrz = 0;
    for (std::size_t i = 0; i < ur.size(); ++i) {
      vrr += (ur[i] - mr) * (ur[i] - mr) / (n - 1);
      vzz += (uz[i] - mz) * (uz[i] - mz) / (n - 1);
      vrz += (ur[i] - mr) * (uz[i] - mz) / (n - 1);
    }
    const double q = mr * mr + mz * mz, a = mz / q, b = -mr / q;
    return std::sqrt((a * a * vrr + b * b * vzz + 2 * a * b * vrz) / n);
  };
  CHECK(r.psi0_sem_grains == Approx(grain_sem(all_r, all_z)).epsilon(1e-9));
  CHECK(r.candidate("psi0_mean_deflected").sem_grains == Approx(grain_sem(defl_r, defl_z)).epsilon(1e-9));
  // Through the files: the same per-seed and pooled values in /scatter.
  std::vector<std::string> files;
  for (std::size_t s = 0; s < 3; ++s) {
    const auto path = scratch(fmt::format("thrown-{}.h5", s)).string();
    std::vector<Grain> g;
    for (std::size_t i = 0; i < d[s].psi.size(); ++i) {
      const Eigen::Vector3d v = d[s].smp.velocity.col(static_cast<Eigen::Index>(i));
      g.push_back({20, d[s].psi[i], std::atan2(v.x(), v.y())});
    }
    Scene sc;
    sc.seed = 41 + static_cast<std::int64_t>(s);
    files.push_back(write_traj(fmt::format("thrown-{}.h5", s), g, sc));
  }
  const auto out = scratch("thrown-out.h5").string();
  run_scatter(spec_of(files), out, prov());
  const gj::io::InputFile in(out);
  // write_traj puts every grain at a fixed speed with v_r = |v| sin psi: the definition again.
  std::vector<double> file_seed;
  double pr = 0, pz = 0;
  for (std::size_t s = 0; s < 3; ++s) {
    double sr = 0, sz = 0;
    for (double p : d[s].psi) {
      sr += std::sin(p);
      sz += std::cos(p);
    }
    pr += sr;
    pz += sz;
    file_seed.push_back(std::acos(sz / std::hypot(sr, sz)));
  }
  const auto got = in.reals("scatter/psi0_seed", {3});
  for (std::size_t s = 0; s < 3; ++s) CHECK(got[s] == Approx(file_seed[s]).epsilon(1e-12));
  CHECK(in.real("scatter/psi0") == Approx(std::acos(pz / std::hypot(pr, pz))).epsilon(1e-12));
  CHECK(in.real("scatter/psi0") > kPi / 2);
}
