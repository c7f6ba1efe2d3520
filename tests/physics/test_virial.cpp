// The contact virial (dem/engine.hpp grain_virial, the frames' /virial) against W = 1/2 F (x) r
// written out in the test for contacts held at a known overlap: two grains, a grain on a wall
// particle, and a static lattice whose contact stress follows from its overlaps alone.
#include <catch2/catch.hpp>

#include <cmath>

#include "dem/engine.hpp"
#include "dem/simulation.hpp"

using namespace gj::dem;
using Eigen::Vector3d;

namespace {
using Tensor = Eigen::Matrix3d;

// Grain p's 3x3 block of the virial (row = force component).
Tensor block(const Eigen::Matrix<double, 9, Eigen::Dynamic>& w, Eigen::Index p) {
  Tensor t;
  for (int a = 0; a < 3; ++a)
    for (int b = 0; b < 3; ++b) t(a, b) = w(3 * a + b, p);
  return t;
}

DemParams::Resolved params(double mu, bool wall) {
  DemParams p;
  p.mu = mu;
  return p.resolve(wall);
}

// docs/MODEL.md's force on i of a new contact: its spring starts at zero and takes g_t dt in the
// step, so F_t = -(k_t dt + eta_t) g_t below the cap;
// written here from the formulas rather than taken from the code.
Vector3d contact_force(const DemParams::Resolved& p, const Vector3d& r_ij, const Vector3d& g, const Vector3d& w_sum) {
  const double r = r_ij.norm();
  const Vector3d n = r_ij / r;
  const double f_n = p.kn * (1.0 - r) - p.eta_n * g.dot(n);
  Vector3d f = f_n * n;
  if (p.mu > 0) {
    const Vector3d g_t = g - g.dot(n) * n - 0.5 * w_sum.cross(n);
    const Vector3d f_t = -(p.kt * p.dt + p.eta_t) * g_t;
    REQUIRE(f_t.norm() < p.mu * f_n);  // (the test's contacts stick: no cap to apply)
    f += f_t;
  }
  return f;
}
}  // namespace

TEST_CASE("two grains at a held overlap: each gets W = 1/2 F (x) r of their contact", "[physics][virial]") {
  for (const double mu : {0.0, 0.5}) {
    // An oblique contact (all nine components nonzero) with a relative velocity that gives the
    // force a tangential part: W is then not symmetric, and the test sees rows from columns.
    const Vector3d axis = Vector3d(1, 2, 2) / 3;
    const double overlap = 0.04;
    gj::ParticleSet g;
    g.resize(2);
    g.position.col(0) = Vector3d(0.3, -0.1, 0.2);
    g.position.col(1) = g.position.col(0) + (1 - overlap) * axis;
    g.velocity.col(0) = Vector3d(0.05, -0.2, 0.1);
    g.velocity.col(1) = Vector3d(-0.1, 0.15, 0.0);
    Simulation sim(params(mu, false), g, std::nullopt, Zone{});
    const auto& s = sim.system();
    REQUIRE(s.contacts == 1);
    const Vector3d r_ij = g.position.col(0) - g.position.col(1);
    const Vector3d f = contact_force(sim.params(), r_ij, g.velocity.col(0) - g.velocity.col(1), Vector3d::Zero());
    // The engine's force agrees with the formula (else the virial would be checked on another force).
    INFO("mu = " << mu << ": engine " << s.a.col(0).transpose() << ", formula " << f.transpose());
    REQUIRE((s.a.col(0) * 1.0 - f).norm() < 1e-12 * f.norm());  // (m = 1)
    const Tensor want = 0.5 * f * r_ij.transpose();  // F^ij (x) r^ij = F^ji (x) r^ji
    const auto w = grain_virial(s);
    INFO("mu = " << mu << "\nwant\n" << want << "\ngrain 0\n" << block(w, 0) << "\ngrain 1\n" << block(w, 1));
    CHECK((block(w, 0) - want).norm() < 1e-12 * want.norm());
    CHECK((block(w, 1) - want).norm() < 1e-12 * want.norm());
    if (mu > 0) CHECK((want - want.transpose()).norm() > 1e-3 * want.norm());
    // The pair's total, W_0 + W_1 = F (x) r, is the contact's whole virial: its trace is F . r.
    CHECK((block(w, 0) + block(w, 1)).trace() == Approx(f.dot(r_ij)).epsilon(1e-12));
  }
}

TEST_CASE("a grain resting on a wall particle: W = 1/2 F (x) r with the wall, nothing without it", "[physics][virial]") {
  const double overlap = 0.03;
  gj::Wall wall;
  wall.anchor = Eigen::Matrix3Xd::Zero(3, 1);
  wall.anchor(2, 0) = -0.5;
  wall.velocity = Eigen::Matrix3Xd::Zero(3, 1);
  gj::ParticleSet g;
  g.resize(1);
  // Off the wall particle's axis, so that the contact normal is oblique.
  const Vector3d axis = Vector3d(0.3, -0.4, std::sqrt(1 - 0.25));
  g.position.col(0) = wall.anchor.col(0) + (1 - overlap) * axis;
  Simulation sim(params(0.2, true), g, wall, Zone{});
  const auto& s = sim.system();
  REQUIRE(s.contacts == 1);
  const Vector3d r_ij = g.position.col(0) - wall.anchor.col(0);
  const Vector3d f = sim.params().kn * overlap * axis;  // at rest: the spring alone
  REQUIRE((s.a.col(0) - f).norm() < 1e-12 * f.norm());
  const Tensor want = 0.5 * f * r_ij.transpose();
  const auto with = grain_virial(s, true), without = grain_virial(s, false);
  INFO("want\n" << want << "\ngot\n" << block(with, 0));
  CHECK((block(with, 0) - want).norm() < 1e-12 * want.norm());
  CHECK(block(without, 0).norm() == 0.0);
}

TEST_CASE("a static simple cubic lattice: the contact stress from its overlaps alone", "[physics][virial]") {
  // Grains at rest on a simple cubic lattice of spacing a = 1 - delta, periodic in nothing but
  // far from its faces in the middle: an inner grain has six contacts, each pushing with
  // k_n delta along the bond, so its virial is diagonal with W_xx = W_yy = W_zz =
  // 2 x 1/2 (k_n delta) a (two bonds per axis), and the contact stress of the lattice
  // sigma = W / a^3 per grain: k_n delta / a^2 on each axis.
  const double delta = 0.01, a = 1 - delta;
  const int side = 5;
  gj::ParticleSet g;
  g.resize(side * side * side);
  for (int i = 0; i < side; ++i)
    for (int j = 0; j < side; ++j)
      for (int k = 0; k < side; ++k) g.position.col((i * side + j) * side + k) = a * Vector3d(i, j, k);
  Simulation sim(params(0.2, false), g, std::nullopt, Zone{});
  const auto& s = sim.system();
  REQUIRE(s.contacts == 3 * side * side * (side - 1));
  const auto w = grain_virial(s);
  const double kn = sim.params().kn;
  for (int i = 1; i < side - 1; ++i)
    for (int j = 1; j < side - 1; ++j)
      for (int k = 1; k < side - 1; ++k) {
        const Tensor t = block(w, (i * side + j) * side + k);
        INFO("grain " << i << " " << j << " " << k << "\n" << t);
        CHECK((t - kn * delta * a * Tensor::Identity()).norm() < 1e-12 * kn * delta);
        CHECK((t / (a * a * a)).trace() / 3 == Approx(kn * delta / (a * a)).epsilon(1e-12));
      }
}
