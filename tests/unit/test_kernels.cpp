// The contact law on the pair loop's vectors (dem/vec4.hpp: one AVX2 register per 3-vector where
// the build has AVX2) gives bitwise what it gives on Eigen's Vector3d, in every branch: new and
// old springs, sticking and slipping, the frictionless law, clipped and unclipped normals; so do
// the wall's tether and link. The physics of the law itself is tested against analytic collisions
// in tests/physics; here the law is also checked, contact by contact, against the formulas of
// docs/MODEL.md written out again in this file. The force pass's distance filter, which picks the
// slots the law sees, is checked against the test per slot.
#include <catch2/catch.hpp>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <random>
#include <utility>
#include <vector>

#include "dem/contact4.hpp"
#include "dem/kernels.hpp"
#include "dem/near_filter.hpp"
#include "dem/pass_view.hpp"
#include "dem/system.hpp"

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


// docs/MODEL.md's contact law written out again, independently of dem/kernels.hpp:
//   n = r_ij/|r_ij|, delta = d - |r_ij|, F_n = k_n delta - eta_n (g.n) (max(F_n, 0) if clipped),
//   g_t = g - (g.n) n - (d/2)(w_i + w_j) x n,
//   spring: projected on the tangent plane, rescaled to its old length, then += g_t dt,
//   F~_t = -k_t spring - eta_t g_t, capped at mu max(F_n, 0) (the spring then holds the cap:
//   spring = -(F_t + eta_t g_t)/k_t), torque on i -(d/2) n x F_t.
struct Reference {
  double kn, eta_n, kt, eta_t, mu;
  bool clip;
  struct Out {
    Vec3 force, torque;
  };
  Out operator()(const Vec3& r_ij, const Vec3& g, const Vec3& w_sum, Vec3& spring, double dt, double d) const {
    const double r = std::sqrt(r_ij.x() * r_ij.x() + r_ij.y() * r_ij.y() + r_ij.z() * r_ij.z());
    const Vec3 n = r_ij / r;
    const double g_n = g.dot(n);
    double f_n = kn * (d - r) - eta_n * g_n;
    if (clip && f_n < 0) f_n = 0;
    const Vec3 g_t = g - g_n * n - (d / 2) * w_sum.cross(n);
    const double old_len = spring.norm();
    Vec3 s = spring - spring.dot(n) * n;
    if (s.norm() > 0) s *= old_len / s.norm();
    s += g_t * dt;
    Vec3 f_t = -kt * s - eta_t * g_t;
    const double limit = mu * (f_n > 0 ? f_n : 0.0);
    if (f_t.norm() > limit) {
      f_t = f_t.norm() > 0 ? Vec3(limit * f_t / f_t.norm()) : Vec3::Zero();
      s = -(f_t + eta_t * g_t) / kt;
    }
    spring = s;
    return {f_n * n + f_t, -(d / 2) * n.cross(f_t)};
  }
};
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

TEST_CASE("the contact law gives docs/MODEL.md's forces, torques and springs, contact by contact", "[kernels]") {
  // Random contacts (approaching and separating, sticking and slipping, F_n of both signs),
  // each followed over five steps with its spring carried from step to step, on the law as
  // the engine compiles it (Eigen vectors) and on Reference: the same to round-off.
  using Frictional = gj::dem::ContactLaw<gj::dem::NormalHooke<false>, gj::dem::CundallStrack>;
  using Clipped = gj::dem::ContactLaw<gj::dem::NormalHooke<true>, gj::dem::CundallStrack>;
  const double kn = 498.0, eta_n = 2.88, kt = 99.6, eta_t = 1.44, dt = 0.002;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(-1, 1), gap(0.0, 0.05);
  int slipping = 0, sticking = 0, pulling = 0;
  for (const bool clip : {false, true})
    for (const double mu : {0.2, 1.0}) {
      const Reference ref{kn, eta_n, kt, eta_t, mu, clip};
      const Frictional law{{kn, eta_n}, {kt, eta_t, mu}};
      const Clipped clipped{{kn, eta_n}, {kt, eta_t, mu}};
      for (int c = 0; c < 4000; ++c) {
        Vec3 dir(u(rng), u(rng), u(rng));
        if (dir.squaredNorm() < 1e-6) continue;
        const Vec3 v_ij(u(rng), u(rng), u(rng)), w_sum = 2 * Vec3(u(rng), u(rng), u(rng));
        const Vec3 turn = 0.05 * Vec3(u(rng), u(rng), u(rng));  // the normal turns from step to step
        // a spring with a component along the normal (the contact has turned since it was set)
        Vec3 s_code = c % 4 == 0 ? Vec3::Zero() : Vec3(0.02 * Vec3(u(rng), u(rng), u(rng)));
        Vec3 s_ref = s_code;
        const double depth = gap(rng);
        for (int step = 0; step < 5; ++step) {
          const Vec3 r_ij = (dir + step * turn).normalized() * (1.0 - depth);
          const double r2 = r_ij.squaredNorm();
          const auto got = clip ? clipped(r_ij, r2, v_ij, w_sum, &s_code, dt) : law(r_ij, r2, v_ij, w_sum, &s_code, dt);
          const auto want = ref(r_ij, v_ij, w_sum, s_ref, dt, 1.0);
          INFO("contact " << c << ", step " << step << ", mu = " << mu << (clip ? ", clipped" : ""));
          const double scale = 1 + want.force.norm();
          REQUIRE((got.force - want.force).norm() < 1e-12 * scale);
          REQUIRE((got.torque - want.torque).norm() < 1e-12 * scale);
          REQUIRE((s_code - s_ref).norm() < 1e-12 * (1 + s_ref.norm()));
          REQUIRE(got.overlap == Approx(depth).margin(1e-15));
          const Vec3 n = r_ij.normalized();
          const double f_n = got.force.dot(n);
          const double f_t = (got.force - f_n * n).norm();
          if (f_n < 0) ++pulling;
          if (f_n > 0 && f_t > 0 && std::abs(f_t - mu * f_n) < 1e-9 * f_n) ++slipping;
          else if (f_n > 0 && f_t < mu * f_n * (1 - 1e-6)) ++sticking;
        }
      }
    }
  // Every branch was met many times: slipping at the cap, sticking below it, and F_n < 0
  // (where the cap is zero: mu max(F_n, 0), not mu |F_n|).
  INFO(slipping << " slipping, " << sticking << " sticking, " << pulling << " with F_n < 0");
  CHECK(slipping > 1000);
  CHECK(sticking > 1000);
  CHECK(pulling > 500);
}

#if defined(__AVX2__)
namespace {
// N contacts at once (dem/contact4.hpp: four with AVX2, eight with AVX-512) against the
// one-contact law, lane by lane, over the same kinds of contacts as compare() and springs along
// the normal (nothing left after turning into the tangent plane).
template <int N, bool Clip>
void compare_lanes(const gj::dem::ContactLaw<gj::dem::NormalHooke<Clip>, gj::dem::CundallStrack>& law,
                   std::uint64_t seed, int& slips) {
  using gj::dem::V4;
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(-1, 1), gap(0.0, 0.05);
  for (int c = 0; c < 20000 / N; ++c) {
    V4 r[N], v[N], w[N], sp[N];
    gj::dem::ContactForce<PairVec> one[N];
    PairVec spring_one[N];
    for (int l = 0; l < N; ++l) {
      Vec3 dir(u(rng), u(rng), u(rng));
      while (dir.squaredNorm() < 1e-6) dir = Vec3(u(rng), u(rng), u(rng));
      const Vec3 r_ij = dir.normalized() * (1.0 - gap(rng));
      const int kind = static_cast<int>(rng() % 5);  // 0 new, 1 along the normal, else any spring
      const Vec3 spring = kind == 0   ? Vec3::Zero()
                          : kind == 1 ? Vec3(0.01 * u(rng) * r_ij)
                                      : Vec3(0.1 * Vec3(u(rng), u(rng), u(rng)));
      double in[12] = {r_ij[0], r_ij[1], r_ij[2], u(rng), u(rng), u(rng), 2 * u(rng), 2 * u(rng), 2 * u(rng),
                       spring[0], spring[1], spring[2]};
      r[l] = gj::dem::load3<V4>(in), v[l] = gj::dem::load3<V4>(in + 3), w[l] = gj::dem::load3<V4>(in + 6);
      sp[l] = spring_one[l] = gj::dem::load3<V4>(in + 9);
      one[l] = law(r[l], gj::dem::dot(r[l], r[l]), v[l], w[l], &spring_one[l], 0.002);
      const double f_n = law.normal(one[l].overlap, gj::dem::dot(v[l], r[l] * (1.0 / std::sqrt(gj::dem::dot(r[l], r[l])))));
      const Vec3 f_t = to_vec3(one[l].force) - f_n * to_vec3(r[l]).normalized();
      if (f_n > 0 && std::abs(f_t.norm() - law.tangential.mu * f_n) < 1e-9 * f_n) ++slips;
    }
    const gj::dem::Lanes3<N> rn = gj::dem::to_lanes<N>(r);
    gj::dem::Lanes3<N> spring_n = gj::dem::to_lanes<N>(sp);
    const gj::dem::LaneContacts<N> lanes =
        gj::dem::contact_lanes<N>(law, rn, gj::dem::x4::dot(rn, rn), gj::dem::to_lanes<N>(v), gj::dem::to_lanes<N>(w),
                                  spring_n, 0.002);
    V4 f[N], t[N], s[N];
    gj::dem::from_lanes(lanes.force, f);
    gj::dem::from_lanes(lanes.torque, t);
    gj::dem::from_lanes(spring_n, s);
    alignas(64) double overlap[N];
    std::memcpy(overlap, &lanes.overlap, sizeof overlap);
    for (int l = 0; l < N; ++l) {
      INFO("contacts " << c << ", lane " << l << " of " << N << ", seed " << seed);
      REQUIRE(same_bits(to_vec3(one[l].force), f[l]));
      REQUIRE(same_bits(to_vec3(one[l].torque), t[l]));
      REQUIRE(same_bits(to_vec3(spring_one[l]), s[l]));
      REQUIRE(same_bits(one[l].overlap, overlap[l]));
    }
  }
}
}  // namespace

TEST_CASE("four contacts at once are bitwise the one-contact law, lane by lane", "[kernels]") {
  using Frictional = gj::dem::ContactLaw<gj::dem::NormalHooke<false>, gj::dem::CundallStrack>;
  using Clipped = gj::dem::ContactLaw<gj::dem::NormalHooke<true>, gj::dem::CundallStrack>;
  static_assert(gj::dem::kHasContact4<Frictional> && gj::dem::kHasContact4<Clipped>);
  int slips = 0;
  compare_lanes<4>(Frictional{{498.0, 2.88}, {99.6, 1.44, 0.2}}, 6, slips);
  // Both regimes were met: some contacts slip (at the cap), some do not.
  CHECK(slips > 1000);
  CHECK(slips < 19000);
  compare_lanes<4>(Clipped{{498.0, 2.88}, {99.6, 1.44, 0.5}}, 7, slips);
}

#if defined(__AVX512F__)
TEST_CASE("eight contacts at once (AVX-512) are bitwise the one-contact law, lane by lane", "[kernels]") {
  using Frictional = gj::dem::ContactLaw<gj::dem::NormalHooke<false>, gj::dem::CundallStrack>;
  using Clipped = gj::dem::ContactLaw<gj::dem::NormalHooke<true>, gj::dem::CundallStrack>;
  static_assert(gj::dem::kLanes == 8);
  int slips = 0;
  compare_lanes<8>(Frictional{{498.0, 2.88}, {99.6, 1.44, 0.2}}, 16, slips);
  CHECK(slips > 1000);
  CHECK(slips < 19000);
  compare_lanes<8>(Clipped{{498.0, 2.88}, {99.6, 1.44, 0.5}}, 17, slips);
}
#endif

namespace {
// N wall links at once (dem/kernels.hpp) against the one-link kernel, lane by lane.
template <int N>
void compare_links() {
  using gj::dem::V4;
  const gj::dem::Link link{10.0, 14.4};
  std::mt19937_64 rng(8);
  std::uniform_real_distribution<double> u(-1, 1);
  for (int c = 0; c < 20000 / N; ++c) {
    V4 r[N], v[N];
    alignas(64) double rest[N];
    for (int l = 0; l < N; ++l) {  // stretched and compressed links, moving apart and together
      double in[6] = {1 + 0.1 * u(rng), 0.1 * u(rng), 0.1 * u(rng), u(rng), u(rng), u(rng)};
      r[l] = gj::dem::load3<V4>(in), v[l] = gj::dem::load3<V4>(in + 3);
      rest[l] = 1 + 0.05 * u(rng);
    }
    V4 lanes[N];
    gj::dem::from_lanes(link(gj::dem::to_lanes<N>(r), gj::dem::to_lanes<N>(v), gj::dem::x4::load<N>(rest)), lanes);
    for (int l = 0; l < N; ++l) {
      INFO("links " << c << ", lane " << l << " of " << N);
      REQUIRE(same_bits(to_vec3(link(r[l], v[l], rest[l])), lanes[l]));
    }
  }
}
}  // namespace

TEST_CASE("four wall links at once are bitwise the one-link kernel, lane by lane", "[kernels]") {
  compare_links<4>();
}
#if defined(__AVX512F__)
TEST_CASE("eight wall links at once (AVX-512) are bitwise the one-link kernel, lane by lane", "[kernels]") {
  compare_links<8>();
}
#endif
#endif

// The distance filter of the force pass (dem/near_filter.hpp: eight slots at a time where this
// file is built with AVX-512, four with AVX2, then one by one) against the test written out per
// slot: listed are exactly the slots in [k0, k1) with r2 = (x^2 + y^2) + z^2 below the law's
// range2 and not zero (a NaN distance is listed, for the law to meet), in slot order; each slot's
// flag is kept where listed and cleared elsewhere in the range, and left alone outside it.
TEST_CASE("the distance filter lists the slots within contact distance, in slot order", "[kernels]") {
  using Law = gj::dem::ContactLaw<gj::dem::NormalHooke<false>, gj::dem::CundallStrack>;
  std::mt19937_64 rng(21);
  std::uniform_real_distribution<double> u(-0.75, 0.75);
  std::uniform_int_distribution<int> flag(0, 1);
  constexpr int n = 80, n_slots = 1003;
  gj::dem::System s;
  s.x.resize(3, n);
  for (int i = 0; i < n; ++i) s.x.col(i) = Vec3(u(rng), u(rng), u(rng));  // distances 0 to 2.6, half within 1
  s.x.col(1) = s.x.col(0);                                                // at distance zero
  s.x.col(3) = s.x.col(2) + Vec3(1.0, 0, 0);                              // exactly d: apart
  s.x.col(5) = s.x.col(4) + Vec3(0, 1.0 - 1e-9, 0);                       // just within
  s.x(0, 6) = std::nan("");
  std::uniform_int_distribution<int> particle(0, n - 1);
  std::vector<std::int32_t> row_of(n_slots);
  s.list.partner.resize(n_slots);
  s.touching.resize(n_slots);
  for (int k = 0; k < n_slots; ++k) {
    row_of[k] = particle(rng), s.list.partner[k] = particle(rng);
    s.touching[k] = static_cast<char>(flag(rng));
  }
  // the special pairs, in the eight-slot, four-slot and one-slot parts of several ranges
  for (const int k : {2, 13, 21, 998, 1001}) row_of[k] = 0, s.list.partner[k] = 1;
  for (const int k : {3, 14, 22, 999}) row_of[k] = 2, s.list.partner[k] = 3;
  for (const int k : {4, 15, 29, 1000}) row_of[k] = 5, s.list.partner[k] = 4;
  for (const int k : {5, 16, 30, 1002}) row_of[k] = 6, s.list.partner[k] = 7;
  const auto within = [&](int k) {
    const Vec3 r = s.x.col(row_of[k]) - s.x.col(s.list.partner[k]);
    const double q = (r[0] * r[0] + r[1] * r[1]) + r[2] * r[2];
    return !(q >= Law::range2) && q != 0.0;
  };
  REQUIRE(!within(2));
  REQUIRE(!within(3));
  REQUIRE(within(4));
  REQUIRE(within(5));
  const std::vector<char> flags = s.touching;
  int listed_in_all = 0;
  for (const auto& [k0, k1] : std::vector<std::pair<int, int>>{{0, n_slots}, {5, n_slots - 2}, {3, 12}, {0, 7}, {9, 9}, {13, 29}}) {
    INFO("slots " << k0 << " to " << k1);
    s.touching = flags;
    std::vector<std::int32_t> listed(static_cast<std::size_t>(k1 - k0));
    const gj::dem::PassView view(s, false);
    const std::int32_t n_near = gj::dem::list_near<Law>(view, row_of.data(), k0, k1, listed.data());
    std::vector<std::int32_t> expected;
    for (int k = k0; k < k1; ++k)
      if (within(k)) expected.push_back(k);
    REQUIRE(std::vector<std::int32_t>(listed.begin(), listed.begin() + n_near) == expected);
    for (int k = 0; k < n_slots; ++k) {
      const bool in_range = k >= k0 && k < k1;
      REQUIRE(s.touching[k] == (in_range ? static_cast<char>(flags[k] && within(k)) : flags[k]));
    }
    listed_in_all += n_near;
  }
  CHECK(listed_in_all > 800);  // both kinds met, in every part
}
