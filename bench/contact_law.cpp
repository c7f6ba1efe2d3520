// What the default contact law costs on its own: its lane form (lib/dem/contact4.hpp, Hooke with
// Cundall-Strack at DemParams' defaults, docs/MODEL.md) over 64 batches of contacts held in L1,
// again and again, with nothing to gather and nothing to sum, so that the batches overlap as far
// as the core allows. Four contacts at a time, and eight where this program is built with
// AVX-512 (bench/contact_law.sh does so where the machine runs it). Prints ns per contact for
// each, the median of REPEAT rounds: the floor of the arithmetic that a contact of the pair pass
// costs beside its gathering and sums (docs/PERFORMANCE.md, "What the targets not met would
// take"). Built and run by bench/contact_law.sh against the built libraries; not part of ctest.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <random>
#include <vector>

#include "dem/contact4.hpp"
#include "dem/params.hpp"

#if !defined(__AVX2__)
#error "bench/contact_law.cpp needs AVX2 (the four-contact law)"
#endif

using namespace gj::dem;

namespace {

// N contacts at a time: prints one line.
template <int N>
void time_lanes(const ContactLaw<NormalHooke<false>, CundallStrack>& law, double dt, int repeat) {
  using P = Reg<N>;
  constexpr int kBatches = 64;
  constexpr long kLoops = 400000 / N;
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-1, 1);
  auto lanes = [&](double s) {
    alignas(64) double v[N];
    for (double& x : v) x = s * u(rng);
    P p;
    std::memcpy(&p, v, sizeof p);
    return p;
  };
  struct Batch {
    Lanes3<N> r, v, w, spring;
    P r2;
  };
  std::vector<Batch> in(kBatches);
  for (auto& b : in) {  // overlaps of 0.02 d, relative velocities and spins of order u0
    b.r = {lanes(1), lanes(1), lanes(1)};
    const P scale = x4::div(x4::broadcast<N>(0.98), x4::sqrt(x4::dot(b.r, b.r)));
    b.r = x4::mul(scale, b.r);
    b.r2 = x4::dot(b.r, b.r);
    b.v = {lanes(1), lanes(1), lanes(1)};
    b.w = {lanes(1), lanes(1), lanes(1)};
    b.spring = {lanes(0.01), lanes(0.01), lanes(0.01)};
  }
  std::vector<double> ns;
  P sink = x4::broadcast<N>(0.0);
  for (int round = 0; round < repeat; ++round) {
    const auto t0 = std::chrono::steady_clock::now();
    for (long k = 0; k < kLoops; ++k)
      for (auto& b : in) {
        Lanes3<N> spring = b.spring;
        const LaneContacts<N> c = contact_lanes<N>(law, b.r, b.r2, b.v, b.w, spring, dt);
        sink = x4::add(sink, x4::add(c.force.x, c.torque.z));
        b.spring.x = x4::mul(spring.x, x4::broadcast<N>(0.5));  // (the next loop reads it)
      }
    const auto t1 = std::chrono::steady_clock::now();
    ns.push_back(std::chrono::duration<double, std::nano>(t1 - t0).count() / (kLoops * kBatches * double(N)));
  }
  std::sort(ns.begin(), ns.end());
  alignas(64) double out[N];
  std::memcpy(out, &sink, sizeof sink);  // (printed, so that the loop is not optimised away)
  std::printf("%s-contact law alone: %.2f ns per contact (median of %d rounds, %.2f to %.2f; sum %.3g)\n",
              N == 4 ? "four" : "eight", ns[ns.size() / 2], repeat, ns.front(), ns.back(), out[0]);
}

}  // namespace

int main() {
  const char* env = std::getenv("REPEAT");
  const int repeat = std::max(1, env ? std::atoi(env) : 5);
  // the defaults (docs/MODEL.md), resolved as demrun resolves them, and their time step
  const DemParams::Resolved p = DemParams{}.resolve();
  const ContactLaw<NormalHooke<false>, CundallStrack> law{NormalHooke<false>::from(p), CundallStrack::from(p)};
  time_lanes<4>(law, p.dt, repeat);
#if defined(__AVX512F__)
  time_lanes<8>(law, p.dt, repeat);
#endif
}
