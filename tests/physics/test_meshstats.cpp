// meshstats against analytic answers, on synthetic trajectories written here: a Maxwellian gas
// with anisotropic temperatures and a drift, a Laplace gas, a static lattice with known contact
// virials, a linear shear field, and two seeds for the standard errors.
#include <catch2/catch.hpp>

#include <cmath>
#include <filesystem>

#include "../support/synthetic_trajectory.hpp"
#include "analysis/meshstats.hpp"
#include "core/error.hpp"

namespace fs = std::filesystem;
using gj::analysis::MeshStats;
using gj::analysis::MeshStatsSpec;
using gj::test::Layout;
using gj::test::Normal;
using gj::test::Scene;
using gj::test::SyntheticFrame;
using gj::test::SyntheticTrajectory;

namespace {

constexpr double kPi = 3.14159265358979323846;

std::string path_of(const std::string& name) { return (gj::test::scratch_dir("meshstats-phys") / name).string(); }

MeshStats analyse(const std::vector<std::string>& files, double tmin = 0, double tmax = 1e9) {
  MeshStatsSpec spec;
  spec.inputs = files;
  spec.tmin = tmin;
  spec.tmax = tmax;
  const auto inputs = gj::analysis::open_trajectories(files);
  gj::analysis::check_inputs(inputs);
  return gj::analysis::compute_meshstats(spec, inputs);
}

double at(const MeshStats& ms, const std::string& name, int k, int e = 0) {
  const auto& f = ms.field(name);
  return f.value[static_cast<std::size_t>(k * f.width + e)];
}
double sem_at(const MeshStats& ms, const std::string& name, int k, int e = 0) {
  const auto& f = ms.field(name);
  return f.sem[static_cast<std::size_t>(k * f.width + e)];
}

// A gas of `n` grains per frame, uniform in 0 < r < r_max, 0 < z < 5, with cylindrical velocity
// drift + sqrt(T_a) * deviate, deviates Gaussian or Laplace, and Gaussian spins about w_bar.
struct Gas {
  int grains = 6000, frames = 20;
  double r_max = 6;
  Eigen::Vector3d drift{0.4, 0.1, -0.7};
  Eigen::Vector3d T{0.04, 0.01, 0.09};
  Eigen::Vector3d w_bar{0.0, 0.3, 0.0};
  double T_w = 0.5;  // variance of each spin component
  bool laplace = false;
  std::uint64_t seed = 1;
};

void write_gas(const std::string& path, const Gas& g, const Scene& scene = Scene()) {
  Layout layout;
  layout.spin = true;
  SyntheticTrajectory traj(path, g.grains, scene, layout);
  Normal rnd(gj::derive_seed(g.seed, "test/gas"));
  for (int f = 0; f < g.frames; ++f) {
    SyntheticFrame fr;
    fr.time = 60 + f;
    fr.position.resize(3, g.grains);
    fr.velocity.resize(3, g.grains);
    fr.spin = Eigen::Matrix3Xd(3, g.grains);
    for (int i = 0; i < g.grains; ++i) {
      const double r = g.r_max * std::sqrt(rnd.uniform()), th = 2 * kPi * rnd.uniform();
      fr.position.col(i) = Eigen::Vector3d(r * std::cos(th), r * std::sin(th), 5 * rnd.uniform());
      Eigen::Vector3d c;
      for (int a = 0; a < 3; ++a) c(a) = g.drift(a) + std::sqrt(g.T(a)) * (g.laplace ? rnd.laplace() : rnd());
      fr.velocity.col(i) = gj::test::from_cylindrical(th, c);
      Eigen::Vector3d w;
      for (int a = 0; a < 3; ++a) w(a) = g.w_bar(a) + std::sqrt(g.T_w) * rnd();
      fr.spin->col(i) = gj::test::from_cylindrical(th, w);
    }
    traj.append(fr);
  }
  traj.commit();
}

}  // namespace

TEST_CASE("Maxwellian gas: n, phi, drift, anisotropic temperatures, R, flatness 3", "[meshstats]") {
  const Gas g;
  const auto file = path_of("maxwell.h5");
  write_gas(file, g);
  const MeshStats ms = analyse({file});
  REQUIRE(ms.mesh.rings == 6);
  CHECK(ms.mesh.dr == Approx(1.0));
  CHECK(ms.spin);
  CHECK(ms.total_frames() == 20);
  const double n_true = g.grains / (kPi * g.r_max * g.r_max * 5);
  for (int k = 0; k < 6; ++k) {
    INFO("ring " << k);
    const double N = static_cast<double>(ms.samples[static_cast<std::size_t>(k)]);
    const double expected = g.grains * g.frames * (2 * k + 1) / 36.0;
    CHECK(std::abs(N - expected) < 5 * std::sqrt(expected));
    CHECK(at(ms, "n", k) == Approx(n_true).epsilon(5 / std::sqrt(expected)));
    CHECK(at(ms, "phi", k) == Approx(at(ms, "n", k) * kPi / 6).epsilon(1e-12));
    const char* v[3] = {"v_r", "v_theta", "v_z"};
    const char* T[3] = {"T_r", "T_theta", "T_z"};
    const char* P[3] = {"P_r", "P_theta", "P_z"};
    for (int a = 0; a < 3; ++a) {
      INFO("component " << a);
      // The drift is in the mean velocity, not in the temperature.
      CHECK(std::abs(at(ms, v[a], k) - g.drift(a)) < 5 * std::sqrt(g.T(a) / N));
      CHECK(at(ms, T[a], k) == Approx(g.T(a)).epsilon(5 * std::sqrt(2 / N)));
      // Kinetic stress only: sigma_aa = n T_a, identically.
      CHECK(at(ms, P[a], k) == Approx(at(ms, "n", k) * at(ms, T[a], k)).epsilon(1e-10));
      CHECK(at(ms, "sigma", k, 4 * a) == at(ms, P[a], k));
      for (int b = 0; b < 3; ++b)
        if (b != a)
          CHECK(std::abs(at(ms, "sigma", k, 3 * a + b)) <
                5 * at(ms, "n", k) * std::sqrt(g.T(a) * g.T(b) / N));
    }
    CHECK(at(ms, "T_g", k) == Approx(g.T.sum() / 3).epsilon(5 * std::sqrt(2 / N)));
    CHECK(at(ms, "P", k) == Approx(at(ms, "n", k) * at(ms, "T_g", k)).epsilon(1e-10));
    // R = I T_w with I = m d^2 / 10: the mean azimuthal spin w_bar is not rotational temperature.
    CHECK(at(ms, "R", k) == Approx(0.1 * g.T_w).epsilon(5 * std::sqrt(2 / (3 * N))));
    // One seed: every standard error is zero.
    CHECK(sem_at(ms, "n", k) == 0);
    CHECK(sem_at(ms, "T_z", k) == 0);
  }
  // Velocity distributions of c_a (unit variance), pooled over the five rings on the target.
  CHECK(ms.vdf_rings == 5);
  const double width = ms.bin_edges[1] - ms.bin_edges[0];
  for (int a = 0; a < 3; ++a) {
    INFO("component " << a);
    CHECK(ms.flatness[a] == Approx(3).margin(0.15));
    double integral = 0, variance = 0;
    for (std::size_t b = 0; b < ms.bins.size(); ++b) {
      integral += ms.f[a][b] * width;
      variance += ms.f[a][b] * width * ms.bins[b] * ms.bins[b];
    }
    CHECK(integral == Approx(1).margin(1e-3));
    CHECK(variance == Approx(1 + width * width / 12).margin(0.02));  // plus the binning's share
    const std::size_t centre = ms.bins.size() / 2;  // the bin [0, width)
    const double c = ms.bins[centre];
    CHECK(ms.f[a][centre] == Approx(std::exp(-c * c / 2) / std::sqrt(2 * kPi)).margin(0.02));
    for (int k = 0; k < 6; ++k) {
      const double N = static_cast<double>(ms.samples[static_cast<std::size_t>(k)]);
      CHECK(ms.flatness_rings[static_cast<std::size_t>(3 * k + a)] == Approx(3).margin(5 * std::sqrt(96 / N)));
    }
  }
}

TEST_CASE("Laplace gas: flatness 6", "[meshstats]") {
  Gas g;
  g.laplace = true;
  g.seed = 5;
  const auto file = path_of("laplace.h5");
  write_gas(file, g);
  const MeshStats ms = analyse({file});
  for (int a = 0; a < 3; ++a) {
    INFO("component " << a);
    CHECK(ms.flatness[a] == Approx(6).margin(0.8));
    // The temperatures still come out right: Laplace deviates have unit variance.
    for (int k = 0; k < 5; ++k) {
      const double N = static_cast<double>(ms.samples[static_cast<std::size_t>(k)]);
      const char* T[3] = {"T_r", "T_theta", "T_z"};
      CHECK(at(ms, T[a], k) == Approx(g.T(a)).epsilon(5 * std::sqrt(5 / N)));
    }
  }
}

namespace {

// A static simple cubic lattice (spacing 0.5, offset 0.25) filling |x|, |y| < 8, -1 < z < 6,
// with the virial W_i = p I + q e_r e_r^T + a e_r e_z^T (Cartesian, at each grain's azimuth).
// Expected, by hand: sigma = n (p I + q e_r e_r + a e_r e_z) in (r, theta, z), per ring, with
// n = (grains in the ring) / V, since each grain's term rotated into its own frame is constant.
void write_lattice(const std::string& path, double p, double q, double a,
                   std::vector<double>& count_in_ring) {
  std::vector<Eigen::Vector3d> sites;
  for (int i = -32; i < 32; ++i)
    for (int j = -32; j < 32; ++j)
      for (int k = -2; k < 12; ++k) sites.emplace_back(0.25 + 0.5 * i, 0.25 + 0.5 * j, 0.25 + 0.5 * k);
  const auto n = static_cast<Eigen::Index>(sites.size());
  SyntheticFrame fr;
  fr.position.resize(3, n);
  fr.velocity.setZero(3, n);
  fr.virial = Eigen::Matrix<double, 9, Eigen::Dynamic>(9, n);
  count_in_ring.assign(6, 0.0);
  for (Eigen::Index i = 0; i < n; ++i) {
    const Eigen::Vector3d x = sites[static_cast<std::size_t>(i)];
    fr.position.col(i) = x;
    const double r = std::hypot(x(0), x(1));
    const Eigen::Vector3d er(x(0) / r, x(1) / r, 0), ez(0, 0, 1);
    const Eigen::Matrix3d W = p * Eigen::Matrix3d::Identity() + q * er * er.transpose() + a * er * ez.transpose();
    for (int u = 0; u < 3; ++u)
      for (int v = 0; v < 3; ++v) (*fr.virial)(3 * u + v, i) = W(u, v);
    const int ring = static_cast<int>(std::floor(r));  // dr = 1
    if (x(2) > 0 && x(2) < 5 && ring < 6) count_in_ring[static_cast<std::size_t>(ring)] += 1;
  }
  SyntheticTrajectory traj(path, n, Scene(), Layout{});
  for (int f = 0; f < 3; ++f) {
    fr.time = 60 + f;
    traj.append(fr);
  }
  traj.commit();
}

}  // namespace

TEST_CASE("static lattice: the contact stress from a known virial in every ring", "[meshstats]") {
  const double p = 0.7, q = 0.3, a = 0.2;
  std::vector<double> count;
  const auto file = path_of("lattice.h5");
  write_lattice(file, p, q, a, count);
  const MeshStats ms = analyse({file});
  for (int k = 0; k < 6; ++k) {
    INFO("ring " << k);
    const double n = count[static_cast<std::size_t>(k)] / (kPi * (2 * k + 1) * 5);
    REQUIRE(n > 0);
    CHECK(at(ms, "n", k) == Approx(n).epsilon(1e-12));
    // (r, theta, z) rows and columns: isotropic p everywhere on the diagonal, the radial q only
    // in sigma_rr (not sigma_thth), and the asymmetric a only in sigma_rz (not sigma_zr).
    const double expected[9] = {p + q, 0, a, 0, p, 0, 0, 0, p};
    for (int e = 0; e < 9; ++e) {
      INFO("sigma entry " << e);
      CHECK(at(ms, "sigma", k, e) == Approx(n * expected[e]).margin(1e-12));
      CHECK(at(ms, "sigma_contact", k, e) == Approx(n * expected[e]).margin(1e-12));
    }
    CHECK(at(ms, "P", k) == Approx(n * (3 * p + q) / 3).epsilon(1e-12));
    CHECK(at(ms, "P_theta", k) == Approx(n * p).epsilon(1e-12));
    CHECK(at(ms, "T_g", k) == 0);  // static: no kinetic part
  }
  // T = 0: c_a is undefined, so the distributions are empty rather than made up.
  CHECK(std::isnan(ms.flatness[0]));
}

TEST_CASE("linear shear v_r = g z, v_z = h r: D_rz = (g + h)/2 on the staggered cells", "[meshstats]") {
  const double g = 0.3, h = -0.2, w0 = -0.8;
  const int n = 8000;
  Normal rnd(17);
  SyntheticTrajectory traj(path_of("shear.h5"), n, Scene(), Layout{});
  for (int f = 0; f < 5; ++f) {
    SyntheticFrame fr;
    fr.time = 60 + f;
    fr.position.resize(3, n);
    fr.velocity.resize(3, n);
    for (int i = 0; i < n; ++i) {
      // Denser near the axis and the target, so that the nominal cell centres would be wrong.
      const double r = 6.5 * rnd.uniform(), th = 2 * kPi * rnd.uniform(), z = 5 * std::pow(rnd.uniform(), 1.5);
      fr.position.col(i) = Eigen::Vector3d(r * std::cos(th), r * std::sin(th), z);
      fr.velocity.col(i) = gj::test::from_cylindrical(th, Eigen::Vector3d(g * z, 0, w0 + h * r));
    }
    traj.append(fr);
  }
  traj.commit();
  const MeshStats ms = analyse({path_of("shear.h5")});
  for (int k = 0; k < 6; ++k) {
    INFO("ring " << k);
    CHECK(at(ms, "dvr_dz", k) == Approx(g).epsilon(1e-9));
    CHECK(at(ms, "dvz_dr", k) == Approx(h).epsilon(1e-9));
    CHECK(at(ms, "D_rz", k) == Approx((g + h) / 2).epsilon(1e-9));
  }
}

TEST_CASE("two seeds: pooled fields and standard errors over seeds", "[meshstats]") {
  Gas g1, g2;
  g1.grains = g2.grains = 1500;
  g1.frames = 8;
  g2.frames = 6;
  g2.seed = 2;
  g2.T(2) = 0.12;  // the second run is hotter along z: a large, known spread
  Scene s1, s2;
  s2.jetgen.set("seed", std::int64_t{12});
  const auto f1 = path_of("seed1.h5"), f2 = path_of("seed2.h5");
  write_gas(f1, g1, s1);
  write_gas(f2, g2, s2);
  const MeshStats a = analyse({f1}), b = analyse({f2}), both = analyse({f1, f2});
  CHECK(both.frames == std::vector<std::size_t>{8, 6});
  for (int k = 0; k < 6; ++k) {
    INFO("ring " << k);
    for (const char* name : {"n", "phi", "v_r", "T_z", "T_g", "P", "R"}) {
      INFO(name);
      // Two seeds: s / sqrt(2) with s = |x1 - x2| / sqrt(2).
      CHECK(sem_at(both, name, k) == Approx(std::abs(at(a, name, k) - at(b, name, k)) / 2).epsilon(1e-9));
    }
    CHECK(sem_at(both, "T_z", k) > 0.01);
    CHECK(sem_at(both, "sigma", k, 8) == Approx(std::abs(at(a, "sigma", k, 8) - at(b, "sigma", k, 8)) / 2).epsilon(1e-9));
    // Pooled, not averaged: n weights the frames, T the grain samples.
    const double Na = static_cast<double>(a.samples[static_cast<std::size_t>(k)]),
                 Nb = static_cast<double>(b.samples[static_cast<std::size_t>(k)]);
    CHECK(at(both, "n", k) == Approx((at(a, "n", k) * 8 + at(b, "n", k) * 6) / 14).epsilon(1e-12));
    const double va = at(a, "v_z", k), vb = at(b, "v_z", k), v = at(both, "v_z", k);
    CHECK(v == Approx((Na * va + Nb * vb) / (Na + Nb)).epsilon(1e-12));
    // Chan's merge: the pooled variance includes the spread of the seeds' means.
    const double Tz = (Na * (at(a, "T_z", k) + (va - v) * (va - v)) + Nb * (at(b, "T_z", k) + (vb - v) * (vb - v))) / (Na + Nb);
    CHECK(at(both, "T_z", k) == Approx(Tz).epsilon(1e-10));
  }
  for (int c = 0; c < 3; ++c) CHECK(both.flatness_sem[c] > 0);
}

TEST_CASE("grains outside the region or scattered are not counted", "[meshstats]") {
  // The same gas twice; the second file has extra grains appended (below the target, above dz,
  // beyond the shifted rings, and scattered grains inside the region), with wild velocities
  // and virials. The fields must be bit for bit the same.
  const Gas g{.grains = 1000, .frames = 4};
  const auto plain = path_of("plain.h5"), extra = path_of("extra.h5");
  write_gas(plain, g);
  const gj::io::InputFile src(plain);
  const std::vector<Eigen::Vector3d> outside{{0.5, 0.5, -0.3}, {1, 2, 5.2}, {-3, 0, 7}, {7.0, 0, 2},
                                             {0, -9, 1}, {2, 2, 2}, {0.2, 0.1, 4.9}};
  const Eigen::Index base = g.grains, n = base + static_cast<Eigen::Index>(outside.size());
  Layout layout;
  layout.spin = true;
  layout.state = true;
  {
    SyntheticTrajectory traj(extra, n, Scene(), layout);
    for (hsize_t f = 0; f < 4; ++f) {
      SyntheticFrame fr;
      fr.time = src.times("grains", "position")[f];
      fr.position.resize(3, n);
      fr.velocity.resize(3, n);
      fr.spin = Eigen::Matrix3Xd::Constant(3, n, 50.0);
      fr.virial = Eigen::Matrix<double, 9, Eigen::Dynamic>::Zero(9, n);
      fr.position.leftCols(base) = src.vectors("grains", "position", f);
      fr.velocity.leftCols(base) = src.vectors("grains", "velocity", f);
      fr.spin->leftCols(base) = src.vectors("grains", "angular_velocity", f);
      fr.state.assign(static_cast<std::size_t>(n), 0);
      for (std::size_t e = 0; e < outside.size(); ++e) {
        const auto i = base + static_cast<Eigen::Index>(e);
        fr.position.col(i) = outside[e];
        fr.velocity.col(i) = Eigen::Vector3d(100, -200, 300);
        fr.virial->col(i).setConstant(1e3);
        if (e >= 5) fr.state[static_cast<std::size_t>(i)] = 1;  // scattered, inside the region
      }
      traj.append(fr);
    }
    traj.commit();
  }
  const MeshStats a = analyse({plain}), b = analyse({extra});
  CHECK(a.samples == b.samples);
  for (std::size_t q = 0; q < a.fields.size(); ++q) {
    INFO(a.fields[q].name);
    REQUIRE(a.fields[q].name == b.fields[q].name);
    for (std::size_t e = 0; e < a.fields[q].value.size(); ++e) {
      const double x = a.fields[q].value[e], y = b.fields[q].value[e];
      CHECK((x == y || (std::isnan(x) && std::isnan(y))));
    }
  }
  for (int c = 0; c < 3; ++c) CHECK(a.flatness[c] == b.flatness[c]);
}

// --- the mean flow subtracted (--mean-flow) --------------------------------------------------

namespace {

using gj::analysis::MeanFlow;

// A gas in ring 0 only (r < 1), uniform in 0 < z < 5, with Maxwellian thermal velocities of
// variance T per component about a mean flow v_z(z, t) = v0 + g z + a_t (or g (floor(z) + 1/2),
// constant on each 1 d slab, with `steps`), and spins about w_theta(z) = h z with variance T_w.
struct Flow {
  int grains = 4000, frames = 10;
  double T = 0.01, g = 0.3, v0 = -0.2;
  double T_w = 0.01, h = 0.3;
  std::vector<double> a;  // per frame, uniform in space; empty: none
  bool steps = false;
  std::uint64_t seed = 1;
};

void write_flow(const std::string& path, const Flow& fl, const Scene& scene = Scene()) {
  Layout layout;
  layout.spin = true;
  SyntheticTrajectory traj(path, fl.grains, scene, layout);
  Normal rnd(gj::derive_seed(fl.seed, "test/flow"));
  const double s = std::sqrt(fl.T), s_w = std::sqrt(fl.T_w);
  for (int f = 0; f < fl.frames; ++f) {
    SyntheticFrame fr;
    fr.time = 60 + f;
    fr.position.resize(3, fl.grains);
    fr.velocity.resize(3, fl.grains);
    fr.spin = Eigen::Matrix3Xd(3, fl.grains);
    const double a_t = fl.a.empty() ? 0.0 : fl.a[static_cast<std::size_t>(f)];
    for (int i = 0; i < fl.grains; ++i) {
      const double r = 0.999 * std::sqrt(rnd.uniform()), th = 2 * kPi * rnd.uniform();
      const double z = 5 * (1 - rnd.uniform());
      fr.position.col(i) = Eigen::Vector3d(r * std::cos(th), r * std::sin(th), z);
      const double mean_z = fl.v0 + a_t + fl.g * (fl.steps ? std::floor(z) + 0.5 : z);
      const Eigen::Vector3d c(s * rnd(), s * rnd(), mean_z + s * rnd());
      fr.velocity.col(i) = gj::test::from_cylindrical(th, c);
      const Eigen::Vector3d w(s_w * rnd(), fl.h * z + s_w * rnd(), s_w * rnd());
      fr.spin->col(i) = gj::test::from_cylindrical(th, w);
    }
    traj.append(fr);
  }
  traj.commit();
}

MeshStats analyse_flow(const std::vector<std::string>& files, MeanFlow mf,
                       std::optional<double> slab_dz = std::nullopt) {
  MeshStatsSpec spec;
  spec.inputs = files;
  spec.tmin = 0;
  spec.tmax = 1e9;
  spec.rings = 1;
  spec.mean_flow = mf;
  spec.slab_dz = slab_dz;
  const auto inputs = gj::analysis::open_trajectories(files);
  gj::analysis::check_inputs(inputs);
  return gj::analysis::compute_meshstats(spec, inputs);
}

// Flatness of x + y, x Gaussian of variance a, y independent of variance b and fourth moment m4.
double flatness_of_sum(double a, double b, double m4) { return (3 * a * a + 6 * a * b + m4) / ((a + b) * (a + b)); }

bool same(double x, double y) { return x == y || (std::isnan(x) && std::isnan(y)); }

}  // namespace

TEST_CASE("mean flow linear in z: mesh keeps g^2 dz^2/12 in T_z, slab g^2 slab_dz^2/12, fit none",
          "[meshstats]") {
  const Flow fl;
  const auto file = path_of("flow-linear.h5");
  write_flow(file, fl);
  const double dz = 5;
  struct Case {
    MeanFlow mf;
    std::optional<double> slab;
    double excess;  // var of the mean flow left in u: g^2 h^2 / 12 for cells of height h
  };
  const Case cases[] = {{MeanFlow::mesh, std::nullopt, dz * dz / 12},
                        {MeanFlow::slab, std::nullopt, 1.0 / 12},  // default slab_dz = 1 d
                        {MeanFlow::slab, 2.5, 2.5 * 2.5 / 12},
                        {MeanFlow::fit, std::nullopt, 0.0}};
  const MeshStats mesh = analyse_flow({file}, MeanFlow::mesh);
  for (const auto& c : cases) {
    INFO("mean flow " << gj::analysis::name_of(c.mf) << " slab_dz " << c.slab.value_or(0));
    const MeshStats ms = analyse_flow({file}, c.mf, c.slab);
    REQUIRE(ms.vdf_rings == 1);
    const double N = static_cast<double>(ms.samples[0]);
    const double b = fl.g * fl.g * c.excess, b_w = fl.h * fl.h * c.excess;
    const double tol = 5 * std::sqrt(2 / N);
    CHECK(at(ms, "T_r", 0) == Approx(fl.T).epsilon(tol));
    CHECK(at(ms, "T_theta", 0) == Approx(fl.T).epsilon(tol));
    CHECK(at(ms, "T_z", 0) == Approx(fl.T + b).epsilon(tol));
    CHECK(at(ms, "T_g", 0) == Approx(fl.T + b / 3).epsilon(tol));
    // The kinetic stress is built on the same u: sigma_aa = n T_a (no contacts here).
    CHECK(at(ms, "P_z", 0) == Approx(at(ms, "n", 0) * at(ms, "T_z", 0)).epsilon(1e-10));
    CHECK(at(ms, "P", 0) == Approx(at(ms, "n", 0) * at(ms, "T_g", 0)).epsilon(1e-10));
    // R = I <|w - w_bar|^2> / 3 with the same mean flow (I = 0.1 for m = d = 1).
    CHECK(at(ms, "R", 0) == Approx(0.1 * (3 * fl.T_w + b_w) / 3).epsilon(tol));
    // The flatness of thermal + the residual of a line over a cell (uniform: m4 = 1.8 b^2).
    CHECK(ms.flatness[2] == Approx(flatness_of_sum(fl.T, b, 1.8 * b * b)).margin(0.15));
    CHECK(ms.flatness[0] == Approx(3).margin(0.15));
    // The mesh's own fields do not depend on the mean flow subtracted.
    for (const char* name : {"n", "phi", "v_r", "v_theta", "v_z", "D_rz", "dvr_dz", "dvz_dr"}) {
      INFO(name);
      CHECK(same(at(ms, name, 0), at(mesh, name, 0)));
    }
    for (int e = 0; e < 9; ++e) CHECK(same(at(ms, "sigma_contact", 0, e), at(mesh, "sigma_contact", 0, e)));
    CHECK(ms.samples == mesh.samples);
  }
  CHECK(at(mesh, "v_z", 0) == Approx(fl.v0 + fl.g * dz / 2).margin(0.01));
  // frame removes the time fluctuation only: the gradient stays, less one degree of freedom
  // per frame (T (1 - 1/n) for n grains per frame).
  const MeshStats frame = analyse_flow({file}, MeanFlow::frame);
  const double N = static_cast<double>(frame.samples[0]);
  CHECK(at(frame, "T_z", 0) ==
        Approx(at(mesh, "T_z", 0) * (1 - fl.frames / N)).epsilon(0.01));
  CHECK(at(frame, "T_z", 0) < at(mesh, "T_z", 0));
}

TEST_CASE("mean flow constant on each slab: slab subtraction leaves a Maxwellian, flatness 3",
          "[meshstats]") {
  Flow fl;
  fl.steps = true;
  fl.seed = 3;
  const auto file = path_of("flow-steps.h5");
  write_flow(file, fl);
  const MeshStats mesh = analyse_flow({file}, MeanFlow::mesh), slab = analyse_flow({file}, MeanFlow::slab);
  const double N = static_cast<double>(slab.samples[0]);
  const double tol = 5 * std::sqrt(2 / N);
  // The steps g (j + 1/2), j = 0..4, equally likely: variance 2 g^2, fourth moment 6.8 g^4.
  const double b = 2 * fl.g * fl.g, m4 = 6.8 * std::pow(fl.g, 4);
  CHECK(at(mesh, "T_z", 0) == Approx(fl.T + b).epsilon(tol));
  CHECK(mesh.flatness[2] == Approx(flatness_of_sum(fl.T, b, m4)).margin(0.15));
  CHECK(at(slab, "T_z", 0) == Approx(fl.T).epsilon(tol));
  for (int a = 0; a < 3; ++a) {
    INFO("component " << a);
    CHECK(slab.flatness[a] == Approx(3).margin(0.15));
    CHECK(slab.flatness_rings[static_cast<std::size_t>(a)] == slab.flatness[a]);  // one ring
  }
  // The distribution of c_z is the unit Gaussian.
  const double width = slab.bin_edges[1] - slab.bin_edges[0];
  const std::size_t centre = slab.bins.size() / 2;
  const double c = slab.bins[centre];
  CHECK(slab.f[2][centre] == Approx(std::exp(-c * c / 2) / std::sqrt(2 * kPi)).margin(0.02));
  double variance = 0;
  for (std::size_t k = 0; k < slab.bins.size(); ++k) variance += slab.f[2][k] * width * slab.bins[k] * slab.bins[k];
  CHECK(variance == Approx(1 + width * width / 12).margin(0.03));
}

TEST_CASE("mean flow changing in time: frame removes it, mesh keeps its variance", "[meshstats]") {
  Flow fl;
  fl.g = 0;
  fl.h = 0;
  fl.seed = 4;
  for (int f = 0; f < fl.frames; ++f) fl.a.push_back(0.25 * std::sin(1.3 * f));
  const auto file = path_of("flow-time.h5");
  write_flow(file, fl);
  double mean = 0, var = 0, m4 = 0;
  for (double x : fl.a) mean += x / fl.frames;
  for (double x : fl.a) {
    var += (x - mean) * (x - mean) / fl.frames;  // every frame holds the same grains
    m4 += std::pow(x - mean, 4) / fl.frames;
  }
  REQUIRE(var > 3 * fl.T);
  const MeshStats mesh = analyse_flow({file}, MeanFlow::mesh), frame = analyse_flow({file}, MeanFlow::frame),
                  slab = analyse_flow({file}, MeanFlow::slab);
  const double N = static_cast<double>(frame.samples[0]);
  const double tol = 5 * std::sqrt(2 / N);
  CHECK(at(mesh, "T_z", 0) == Approx(fl.T + var).epsilon(tol));
  CHECK(mesh.flatness[2] == Approx(flatness_of_sum(fl.T, var, m4)).margin(0.15));
  // Slabs pool the frames: the time fluctuation stays.
  CHECK(at(slab, "T_z", 0) == Approx(fl.T + var).epsilon(tol));
  CHECK(at(frame, "T_z", 0) == Approx(fl.T * (1 - fl.frames / N)).epsilon(tol));
  for (int a = 0; a < 3; ++a) CHECK(frame.flatness[a] == Approx(3).margin(0.15));
  CHECK(at(frame, "P_z", 0) == Approx(at(frame, "n", 0) * at(frame, "T_z", 0)).epsilon(1e-10));
  CHECK(at(frame, "R", 0) == Approx(0.1 * fl.T_w).epsilon(tol));
  CHECK(at(frame, "v_z", 0) == at(mesh, "v_z", 0));
}

TEST_CASE("mean flow per seed: pooled means span the seeds, each seed's fields its own", "[meshstats]") {
  Flow f1, f2;
  f1.grains = f2.grains = 2000;
  f2.seed = 2;
  f2.v0 = f1.v0 + 0.4;  // the seeds' mean flows differ by a constant: (0.2)^2 in the pooled T_z
  Scene s2;
  s2.jetgen.set("seed", std::int64_t{12});
  const auto p1 = path_of("flow-seed1.h5"), p2 = path_of("flow-seed2.h5");
  write_flow(p1, f1);
  write_flow(p2, f2, s2);
  for (const MeanFlow mf : {MeanFlow::slab, MeanFlow::fit, MeanFlow::frame}) {
    INFO("mean flow " << gj::analysis::name_of(mf));
    const MeshStats a = analyse_flow({p1}, mf), b = analyse_flow({p2}, mf), both = analyse_flow({p1, p2}, mf);
    const double Na = static_cast<double>(a.samples[0]), Nb = static_cast<double>(b.samples[0]);
    const double spread = mf == MeanFlow::frame ? 0.0 : Na * Nb / ((Na + Nb) * (Na + Nb)) * 0.4 * 0.4;
    const double excess = mf == MeanFlow::slab ? f1.g * f1.g / 12 : mf == MeanFlow::fit ? 0.0 : f1.g * f1.g * 25 / 12;
    CHECK(at(both, "T_z", 0) == Approx(f1.T + excess + spread).epsilon(5 * std::sqrt(2 / (Na + Nb))));
    CHECK(sem_at(both, "T_z", 0) == Approx(std::abs(at(a, "T_z", 0) - at(b, "T_z", 0)) / 2).epsilon(1e-9));
    CHECK(sem_at(both, "T_z", 0) < 0.1 * (f1.T + excess));
    CHECK(both.flatness_sem[2] > 0);
  }
}
