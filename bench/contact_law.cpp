// What the default contact law costs on its own: the four-contact form (lib/dem/contact4.hpp,
// Hooke with Cundall-Strack at DemParams' defaults, docs/MODEL.md) over 64 batches of four contacts held
// in L1, again and again, with nothing to gather and nothing to sum, so that the batches overlap
// as far as the core allows. Prints ns per contact, the median of REPEAT rounds: the floor of
// the arithmetic that a contact of the pair pass costs beside its gathering and sums
// (docs/PERFORMANCE.md, "What the targets not met would take"). Built and run by
// bench/contact_law.sh against the built libraries; not part of ctest.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <random>
#include <vector>

#include "dem/contact4.hpp"
#include "dem/params.hpp"

#if !defined(__AVX2__)
#error "bench/contact_law.cpp needs AVX2 (the four-contact law)"
#endif

using namespace gj::dem;

int main() {
  const char* env = std::getenv("REPEAT");
  const int repeat = std::max(1, env ? std::atoi(env) : 5);
  // the defaults (docs/MODEL.md), resolved as demrun resolves them, and their time step
  const DemParams::Resolved p = DemParams{}.resolve();
  const ContactLaw<NormalHooke<false>, CundallStrack> law{NormalHooke<false>::from(p), CundallStrack::from(p)};
  constexpr int kBatches = 64;
  constexpr long kLoops = 100000;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  auto lanes = [&](double s) { return _mm256_set_pd(s * u(rng), s * u(rng), s * u(rng), s * u(rng)); };
  struct Batch {
    X4 r, v, w, spring;
    __m256d r2;
  };
  std::vector<Batch> in(kBatches);
  for (auto& b : in) {  // overlaps of 0.02 d, relative velocities and spins of order u0
    b.r = {lanes(1), lanes(1), lanes(1)};
    const __m256d scale = _mm256_div_pd(_mm256_set1_pd(0.98), _mm256_sqrt_pd(x4::dot(b.r, b.r)));
    b.r = x4::mul(scale, b.r);
    b.r2 = x4::dot(b.r, b.r);
    b.v = {lanes(1), lanes(1), lanes(1)};
    b.w = {lanes(1), lanes(1), lanes(1)};
    b.spring = {lanes(0.01), lanes(0.01), lanes(0.01)};
  }
  std::vector<double> ns;
  __m256d sink = _mm256_setzero_pd();
  for (int round = 0; round < repeat; ++round) {
    const auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < kLoops; ++k)
      for (auto& b : in) {
        X4 spring = b.spring;
        const Contact4 c = contact4(law, b.r, b.r2, b.v, b.w, spring, p.dt);
        sink = _mm256_add_pd(sink, _mm256_add_pd(c.force.x, c.torque.z));
        b.spring.x = _mm256_mul_pd(spring.x, _mm256_set1_pd(0.5));  // (the next loop reads it)
      }
    const auto t1 = std::chrono::steady_clock::now();
    ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / (kLoops * kBatches * 4.0));
  }
  std::sort(ns.begin(), ns.end());
  alignas(32) double out[4];
  _mm256_store_pd(out, sink);  // (printed, so that the loop is not optimised away)
  std::printf("four-contact law alone: %.2f ns per contact (median of %d rounds, %.2f to %.2f; sum %.3g)\n",
              ns[ns.size() / 2], repeat, ns.front(), ns.back(), out[0]);
}
