#pragma once
// The OpenMP team, whether or not the build has OpenMP (then one thread).
#ifdef _OPENMP
#include <omp.h>
#endif

namespace gj {

// The threads a parallel region started now would get.
inline int max_threads() {
#ifdef _OPENMP
  return omp_get_max_threads();
#else
  return 1;
#endif
}

// The cores this process may run on (OpenMP's count).
inline int cores() {
#ifdef _OPENMP
  return omp_get_num_procs();
#else
  return 1;
#endif
}

// The threads of the parallel regions from now on (--threads); 0 means all cores.
inline void set_threads([[maybe_unused]] int threads) {
#ifdef _OPENMP
  omp_set_num_threads(threads > 0 ? threads : cores());
#endif
}

// Within a scope, parallel regions get `n` threads; the setting before is restored at its end.
class ThreadLimit {
 public:
  explicit ThreadLimit(int n) : before_(max_threads()) { set(n); }
  ~ThreadLimit() { set(before_); }
  ThreadLimit(const ThreadLimit&) = delete;
  ThreadLimit& operator=(const ThreadLimit&) = delete;

 private:
  static void set([[maybe_unused]] int n) {
#ifdef _OPENMP
    omp_set_num_threads(n);
#endif
  }
  int before_;
};

// Inside a parallel region: its size and this thread's number.
struct Team {
  int size = 1, me = 0;
};
inline Team this_team() {
#ifdef _OPENMP
  return {omp_get_num_threads(), omp_get_thread_num()};
#else
  return {};
#endif
}

}  // namespace gj
