// What one build of the pair list costs (lib/dem/neighbor.cpp: the cell search, the rows and the
// reverse index), on the standard scene's jet as jetgen makes it (D_jet = 10 d, L = 200 d, fill
// 0.9, seed 11: 20,504 grains) beside its target (D_tar = 22 d, 439 particles), every particle
// listed, at the skin of the default (cutoff 1.2 d). The crystal's pairs are those of the awake
// crystal in a run; the flow's are not in it. Prints the pairs and the time per build, the
// median of REPEAT rounds of BUILDS builds each, on the OpenMP threads it is given. Built and run
// by bench/pair_build.sh against the built libraries; not part of ctest.
#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <vector>

#include <malloc.h>

#include "dem/neighbor.hpp"
#include "scene/jet.hpp"
#include "scene/wall.hpp"

int main() {
  auto env = [](const char* name, int fallback) {
    const char* v = std::getenv(name);
    return std::max(1, v ? std::atoi(v) : fallback);
  };
  const int repeat = env("REPEAT", 7), builds = env("BUILDS", 100);
  // (as demrun: memory one build frees serves the next, docs/PERFORMANCE.md)
  mallopt(M_MMAP_THRESHOLD, 1 << 30);
  mallopt(M_TRIM_THRESHOLD, 1 << 30);
  gj::scene::JetSpec js;
  js.diameter = 10;
  js.length = 200;
  js.fill = 0.9;
  js.seed = 11;
  gj::scene::WallSpec ws;
  ws.diameter = 22;
  const auto grains = gj::scene::build_jet(js).grains;
  const auto wall = gj::scene::build_wall(ws);
  const Eigen::Index ng = grains.position.cols(), n = ng + wall.size();
  Eigen::Matrix3Xd x(3, n);
  x << grains.position, wall.anchor;
  std::vector<std::int32_t> members(static_cast<std::size_t>(n));
  for (Eigen::Index i = 0; i < n; ++i) members[static_cast<std::size_t>(i)] = static_cast<std::int32_t>(i);
  std::vector<double> us;
  std::size_t pairs = 0;
  Eigen::Matrix3Xd reuse;
  for (int r = 0; r < repeat; ++r) {
    const auto t0 = std::chrono::steady_clock::now();
    for (int b = 0; b < builds; ++b) {
      gj::dem::PairList list = gj::dem::build_cell_list(x, members, ng, 1.2, std::move(reuse));
      pairs = list.size();
      reuse = std::move(list.x_ref);
    }
    us.push_back(std::chrono::duration<double, std::micro>(std::chrono::steady_clock::now() - t0).count() / builds);
  }
  std::sort(us.begin(), us.end());
  std::printf("%lld particles, %zu pairs: %.0f us per build (median of %d rounds of %d; %.0f-%.0f us)\n",
              static_cast<long long>(n), pairs, us[us.size() / 2], repeat, builds, us.front(), us.back());
}
