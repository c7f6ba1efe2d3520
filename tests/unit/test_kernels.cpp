// The contact law on the pair loop's vectors (dem/vec4.hpp: one AVX2 register per 3-vector where
// the build has AVX2) gives bitwise what it gives on Eigen's Vector3d, in every branch: new and
// old springs, sticking and slipping, the frictionless law, clipped and unclipped normals; so do
// the wall's tether and link. The physics of the law itself is tested against analytic collisions
// in tests/physics.
#include <catch2/catch.hpp>

#include <cstring>
#include <random>

#include "dem/kernels.hpp"

using gj::dem::PairVec;
using gj::dem::Vec3;

namespace {

bool same_bits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }
Vec3 to_vec3(const PairVec& v) {
  double p[4] = {};
  gj::dem::store3(p, v);
  return {p[0], p[1], p[2]};
}
bool same_bits(const Vec3& a, const PairVec& b) {
  const Vec3 c = to_vec3(b);
  return same_bits(a[0], c[0]) && same_bits(a[1], c[1]) && same_bits(a[2], c[2]);
}

template <class Law>
void compare(const Law& law, std::uint64_t seed, int& slips) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1), gap(0.0, 0.05);
  for (int c = 0; c < 20000; ++c) {
    // A contact with overlap up to 0.05 d, relative velocities up to ~u0, spins up to ~u0/d and a
    // spring from zero (a new contact) to ~0.1 d (beyond the Coulomb cap: slipping).
    Vec3 dir(u(rng), u(rng), u(rng));
    if (dir.squaredNorm() < 1e-6) continue;
    const Vec3 r_ij = dir.normalized() * (1.0 - gap(rng));
    const double r2 = r_ij.squaredNorm();
    const Vec3 v_ij(u(rng), u(rng), u(rng)), w_sum = 2 * Vec3(u(rng), u(rng), u(rng));
    Vec3 spring = c % 4 == 0 ? Vec3::Zero() : Vec3(0.1 * Vec3(u(rng), u(rng), u(rng)));
    double in[12] = {r_ij[0], r_ij[1], r_ij[2], v_ij[0], v_ij[1], v_ij[2], w_sum[0], w_sum[1], w_sum[2],
                     spring[0], spring[1], spring[2]};
    PairVec spring_p = gj::dem::load3<PairVec>(in + 9);
    const auto e = law(r_ij, r2, v_ij, w_sum, &spring, 0.002);
    const auto p = law(gj::dem::load3<PairVec>(in), r2, gj::dem::load3<PairVec>(in + 3),
                       gj::dem::load3<PairVec>(in + 6), &spring_p, 0.002);
    INFO("contact " << c << " of seed " << seed);
    REQUIRE(same_bits(e.force, p.force));
    REQUIRE(same_bits(e.torque, p.torque));
    REQUIRE(same_bits(e.overlap, p.overlap));
    REQUIRE(same_bits(spring, spring_p));
    if constexpr (Law::history_size > 0) {
      // Count the slipping contacts (|F_t| at the cap), so that the test can show it met both.
      const double f_n = law.normal(e.overlap, v_ij.dot(r_ij / std::sqrt(r2)));
      const Vec3 f_t = e.force - f_n * (r_ij / std::sqrt(r2));
      if (f_n > 0 && std::abs(f_t.norm() - law.tangential.mu * f_n) < 1e-9 * f_n) ++slips;
    }
  }
}

}  // namespace

TEST_CASE("the contact law on the pair loop's vectors is bitwise the law on Eigen vectors", "[kernels]") {
  using Frictional = gj::dem::ContactLaw<gj::dem::NormalHooke<false>, gj::dem::CundallStrack>;
  const Frictional law{{498.0, 2.88}, {99.6, 1.44, 0.2}};
  int slips = 0;
  compare(law, 1, slips);
  // Both regimes were met: some contacts slip (at the cap), some do not.
  CHECK(slips > 1000);
  CHECK(slips < 19000);
  using Clipped = gj::dem::ContactLaw<gj::dem::NormalHooke<true>, gj::dem::CundallStrack>;
  compare(Clipped{{498.0, 2.88}, {99.6, 1.44, 0.5}}, 2, slips);
  using Smooth = gj::dem::ContactLaw<gj::dem::NormalHooke<false>, gj::dem::Frictionless>;
  int none = 0;
  compare(Smooth{{498.0, 2.88}, {}}, 3, none);
  // The wall's tether and link kernels.
  {
    const gj::dem::Tether tether{10.0, 14.4};
    const gj::dem::Link link{10.0, 14.4};
    std::mt19937_64 rng(5);
    std::uniform_real_distribution<double> u(-1, 1);
    for (int c = 0; c < 10000; ++c) {
      double in[9] = {1 + 0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng), u(rng), u(rng), u(rng), 0.01 * u(rng), 0.01 * u(rng), u(rng)};
      const Vec3 r(in[0], in[1], in[2]), v(in[3], in[4], in[5]), anchor(in[6], in[7], in[8]);
      const PairVec rp = gj::dem::load3<PairVec>(in), vp = gj::dem::load3<PairVec>(in + 3),
                    ap = gj::dem::load3<PairVec>(in + 6);
      REQUIRE(same_bits(tether(r, anchor, v), tether(rp, ap, vp)));
      REQUIRE(same_bits(link(r, v, 1.0), link(rp, vp, 1.0)));
    }
  }
  // The vector operations by themselves, against Eigen's.
  std::mt19937_64 rng(4);
  std::uniform_real_distribution<double> u(-10, 10);
  for (int c = 0; c < 10000; ++c) {
    double in[6] = {u(rng), u(rng), u(rng), u(rng), u(rng), u(rng)};
    const Vec3 a(in[0], in[1], in[2]), b(in[3], in[4], in[5]);
    const PairVec ap = gj::dem::load3<PairVec>(in), bp = gj::dem::load3<PairVec>(in + 3);
    REQUIRE(same_bits(a.dot(b), gj::dem::dot(ap, bp)));
    REQUIRE(same_bits(a.cross(b), gj::dem::cross(ap, bp)));
    REQUIRE(same_bits(Vec3(a - 0.5 * b), ap - 0.5 * bp));
    REQUIRE(same_bits(Vec3(-(a + b) / 3.0), -(ap + bp) / 3.0));
  }
}
