// What synchronising two threads costs on this machine: an empty OpenMP parallel region (the
// fork and join that each two-thread step of demrun pays once, and each list build several
// times), the same with demrun's reduction clauses, and one round trip of a flag between two
// threads spinning on it (the least that any hand-off between the cores costs; demrun's waits
// for another range's integration or pair pass are such hand-offs). Prints TSC cycles per
// operation, the median of REPEAT rounds. Built and run by bench/fork_join.sh; not part of ctest.
#include <omp.h>
#include <x86intrin.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <cstdlib>
#include <thread>
#include <vector>

namespace {
constexpr long kRegions = 100000, kTrips = 200000;

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

double empty_region() {
  const auto t0 = __rdtsc();
  long sink = 0;
  for (long i = 0; i < kRegions; ++i) {
#pragma omp parallel
    {
      if (omp_get_thread_num() < 0) ++sink;  // (never: keeps the region from being removed)
    }
  }
  if (sink) std::puts("");
  return static_cast<double>(__rdtsc() - t0) / kRegions;
}

double region_with_reductions() {
  long contacts = 0;
  double max_overlap = 0;
  const auto t0 = __rdtsc();
  for (long i = 0; i < kRegions; ++i) {
#pragma omp parallel reduction(+ : contacts) reduction(max : max_overlap)
    {
      contacts += 1;
      max_overlap = std::max(max_overlap, static_cast<double>(omp_get_thread_num()));
    }
  }
  if (contacts != 2 * kRegions) std::puts("(unexpected team size)");
  return static_cast<double>(__rdtsc() - t0) / kRegions;
}

double flag_round_trip() {
  alignas(64) static std::atomic<long> go{0};
  alignas(64) static std::atomic<long> back{0};
  go = 0;
  back = 0;
  std::thread other([] {
    for (long g = 1; g <= kTrips; ++g) {
      while (go.load(std::memory_order_acquire) < g) _mm_pause();
      back.store(g, std::memory_order_release);
    }
  });
  const auto t0 = __rdtsc();
  for (long g = 1; g <= kTrips; ++g) {
    go.store(g, std::memory_order_release);
    while (back.load(std::memory_order_acquire) < g) _mm_pause();
  }
  const auto t1 = __rdtsc();
  other.join();
  return static_cast<double>(t1 - t0) / kTrips;
}
}  // namespace

int main() {
  const char* r = std::getenv("REPEAT");
  const int repeat = std::max(1, r ? std::atoi(r) : 5);
  omp_set_num_threads(2);
  std::vector<double> a, b, c;
  for (int k = 0; k < repeat; ++k) {
    a.push_back(empty_region());
    b.push_back(region_with_reductions());
    c.push_back(flag_round_trip());
  }
  std::printf("two threads, TSC cycles per operation (median of %d rounds):\n", repeat);
  std::printf("  empty OpenMP parallel region              %8.0f\n", median(a));
  std::printf("  region with demrun's two reductions       %8.0f\n", median(b));
  std::printf("  flag round trip between spinning threads  %8.0f\n", median(c));
}
