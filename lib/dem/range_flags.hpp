#pragma once
// The flags by which the threads of the several-thread force pass tell each other how far they
// have come (pairs_parallel.hpp), and the waits on them: no barrier inside the pass's region.
#include <atomic>
#include <cstdint>
#include <thread>

namespace gj::dem {

// How far a piece of work has come in one call of the pass: (call number << 32) | entries done.
// It only grows, from call to call and within one. In a cache line of its own: the two cores
// would otherwise move the line between them at each report.
struct alignas(64) Flag {
  std::atomic<std::int64_t> done{0};
};

inline void report(Flag& f, std::int64_t pass, std::int64_t entries) {
  f.done.store((pass << 32) | entries, std::memory_order_release);
}

// A wait spins, and after kSpins turns also yields its core at each turn: the thread waited
// for may then be off its core (more threads than cores, or another program running), and a
// wait that only spun would hold the core it needs (docs/PERFORMANCE.md, "The thread split").
// The waits of a run on free cores end well before that.
inline constexpr int kSpins = 1 << 14;
inline void await(const Flag& f, std::int64_t pass, std::int64_t need) {
  for (int turn = 0; f.done.load(std::memory_order_acquire) < ((pass << 32) | need);) {
    if (turn == kSpins) {
      std::this_thread::yield();
      continue;
    }
    ++turn;
#if defined(__x86_64__) || defined(__i386__)
    __builtin_ia32_pause();
#endif
  }
}

}  // namespace gj::dem
