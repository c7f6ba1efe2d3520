#include "dem/integrate.hpp"

#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace gj::dem {

void Runs::update(const System& s) {
  if (current(s)) return;
  version_ = s.list_version;
  flags_changed_ = false;
  runs_.clear();
  const auto n = static_cast<std::int64_t>(s.awake.size()), ng = static_cast<std::int64_t>(s.n_grains);
  for (std::int64_t m = 0; m < n;) {
    const std::int64_t i = s.awake[m];
    if (!s.active[i]) {
      ++m;
      continue;
    }
    std::int64_t len = 1;
    while (m + len < n && s.awake[m + len] == i + len && s.active[i + len] && (i + len < ng) == (i < ng)) ++len;
    runs_.push_back({m, static_cast<std::int32_t>(i), static_cast<std::int32_t>(len)});
    m += len;
  }
}

// Each leaving grain in a run splits it in two (either may be empty), which is what update()
// gives for the new flags (a run is a maximal stretch of consecutive active particles, so its ends
// stay ends). Dormant grains are in no run.
void Runs::leave(const System& s, const std::vector<std::int32_t>& leaving) {
  if (!current(s)) {
    flags_changed_ = true;
    return;
  }
  for (const auto i : leaving) {
    auto r = std::upper_bound(runs_.begin(), runs_.end(), i, [](std::int32_t g, const Run& run) { return g < run.i; });
    if (r == runs_.begin()) continue;
    --r;
    const std::int32_t at = i - r->i;
    if (at >= r->len) continue;
    const Run tail{r->m + at + 1, i + 1, r->len - at - 1};
    r->len = at;
    if (tail.len > 0) r = runs_.insert(r + 1, tail) - 1;
    if (r->len == 0) runs_.erase(r);
  }
}

void freeze(System& s, Eigen::Index i) {
  s.v_prev.col(i) = s.v.col(i);
  s.a.col(i).setZero();
  s.a_prev.col(i).setZero();
  if (s.has_spin) {
    s.alpha.col(i).setZero();
    s.alpha_prev.col(i).setZero();
  }
}

namespace {
#if defined(__AVX2__)
// Integrate::check and FrontScan for the four consecutive particles i .. i + 3 (entries m .. m
// + 3 of System::awake) of a run, four lanes at a time: their positions (and reference
// positions) are 12 consecutive doubles, turned into x, y and z of the four. The same IEEE
// operations per particle as the scalar code, so the same findings; the rare particle that
// leaves or may be the front is then handled alone.
template <bool Predict>
[[gnu::always_inline]] inline void check_scan4(const Integrate& in, const FrontScan& scan, std::int64_t m,
                                               std::int64_t i, bool& moved, Integrate::Ahead& ahead,
                                               std::vector<std::int32_t>& leaving, bool& wake) {
  // (a0 a1 a2 a3, b0 .., c0 ..) = (x0 y0 z0 x1, y1 z1 x2 y2, z2 x3 y3 z3): per component c, the
  // four particles' values.
  auto transpose = [](__m256d a, __m256d b, __m256d c, __m256d& x, __m256d& y, __m256d& z) {
    x = _mm256_permute4x64_pd(_mm256_blend_pd(_mm256_blend_pd(a, b, 0b0100), c, 0b0010), _MM_SHUFFLE(1, 2, 3, 0));
    y = _mm256_permute4x64_pd(_mm256_blend_pd(_mm256_blend_pd(b, a, 0b0010), c, 0b0100), _MM_SHUFFLE(2, 3, 0, 1));
    z = _mm256_permute4x64_pd(_mm256_blend_pd(_mm256_blend_pd(c, b, 0b0010), a, 0b0100), _MM_SHUFFLE(3, 0, 1, 2));
  };
  const double* px = in.x + 3 * i;
  const double* pr = in.x_ref + 3 * i;
  const __m256d a = _mm256_loadu_pd(px), b = _mm256_loadu_pd(px + 4), c = _mm256_loadu_pd(px + 8);
  __m256d dx, dy, dz;
  transpose(_mm256_sub_pd(a, _mm256_loadu_pd(pr)), _mm256_sub_pd(b, _mm256_loadu_pd(pr + 4)),
            _mm256_sub_pd(c, _mm256_loadu_pd(pr + 8)), dx, dy, dz);
  // d2 = (dx^2 + dy^2) + dz^2, as check() sums it from zero
  const __m256d d2 = _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(dx, dx), _mm256_mul_pd(dy, dy)), _mm256_mul_pd(dz, dz));
  if (_mm256_movemask_pd(_mm256_cmp_pd(d2, _mm256_set1_pd(in.limit), _CMP_GT_OQ))) moved = true;
  if constexpr (Predict) {
    const __m128d h = _mm_max_pd(_mm256_castpd256_pd128(d2), _mm256_extractf128_pd(d2, 1));
    ahead.d2 = std::max(ahead.d2, std::max(_mm_cvtsd_f64(h), _mm_cvtsd_f64(_mm_unpackhi_pd(h, h))));
  }
  __m256d x, y, z;
  transpose(a, b, c, x, y, z);
  int leave = 0, high = 0;
  if (m < scan.awake_grains)  // (a run is all grains or all wall particles) x^2 + y^2 > r2 || z < z_min
    leave = _mm256_movemask_pd(_mm256_or_pd(
        _mm256_cmp_pd(_mm256_add_pd(_mm256_mul_pd(x, x), _mm256_mul_pd(y, y)), _mm256_set1_pd(scan.r2), _CMP_GT_OQ),
        _mm256_cmp_pd(z, _mm256_set1_pd(scan.z_min), _CMP_LT_OQ)));
  if (scan.front) {  // height (up_x x + up_y y) + up_z z > h_wake, as Eigen's dot
    const __m256d h = _mm256_add_pd(
        _mm256_add_pd(_mm256_mul_pd(_mm256_set1_pd(scan.up[0]), x), _mm256_mul_pd(_mm256_set1_pd(scan.up[1]), y)),
        _mm256_mul_pd(_mm256_set1_pd(scan.up[2]), z));
    high = _mm256_movemask_pd(_mm256_cmp_pd(h, _mm256_set1_pd(scan.h_wake), _CMP_GT_OQ));
  }
  if ((leave | high) == 0) return;  // (nearly always: a loop over the lanes would cost a mispredicted exit)
  for (int l = 0; l < 4; ++l) {
    if (leave >> l & 1) leaving.push_back(static_cast<std::int32_t>(i + l));
    if ((high >> l & 1) && scan.disturbed(m + l, i + l)) wake = true;
  }
}
#endif
}  // namespace

void IntegrationWork::integrate(std::int64_t m0, std::int64_t m1, int thread) {
  Thread& t = per_[thread];
  switch (stage_) {
    case Stage::ab2:
      if (predict_)
        run<Stage::ab2, true>(m0, m1, t);
      else
        run<Stage::ab2, false>(m0, m1, t);
      break;
    case Stage::euler_start:
      if (predict_)
        run<Stage::euler_start, true>(m0, m1, t);
      else
        run<Stage::euler_start, false>(m0, m1, t);
      break;
    case Stage::verlet_first_half: run<Stage::verlet_first_half, false>(m0, m1, t); break;
  }
}

void IntegrationWork::dormant(int thread, int team) {
  // (locals: the loop's stores and calls could otherwise change every member it reads)
  const std::int32_t* dormant = dormant_;
  double* x = in_.x;
  const Eigen::Vector3d dxd = dx_dormant_;
  const std::int64_t m0 = n_dormant_ * thread / team, m1 = n_dormant_ * (thread + 1) / team;
  if (!check_dormant_) {
    for (std::int64_t m = m0; m < m1; ++m) Eigen::Map<Eigen::Vector3d>(x + 3 * static_cast<std::int64_t>(dormant[m])) += dxd;
    return;
  }
  const FrontScan scan = scan_;
  std::vector<std::int32_t>& leaving = per_[thread].leaving;
  for (std::int64_t m = m0; m < m1; ++m) {
    Eigen::Map<Eigen::Vector3d>(x + 3 * static_cast<std::int64_t>(dormant[m])) += dxd;
    if (scan.leaves(dormant[m])) leaving.push_back(dormant[m]);
  }
}

void IntegrationWork::merge(bool& moved, Integrate::Ahead& ahead, Scan& found) const {
  for (const auto& t : per_) {
    moved = moved || t.moved;
    ahead.d2 = std::max(ahead.d2, t.ahead.d2);
    ahead.speed = std::max(ahead.speed, t.ahead.speed);
    found.leaving.insert(found.leaving.end(), t.leaving.begin(), t.leaving.end());
    found.wake = found.wake || t.wake;
  }
}

template <Stage S, bool Predict>
void IntegrationWork::run(std::int64_t m0, std::int64_t m1, Thread& t) {
  // Local copies: the shared state is reached through pointers, which every store of a double
  // might alias.
  const Integrate in = in_;
  const FrontScan scan = scan_;
  bool moved = t.moved, wake = t.wake;
  Integrate::Ahead ahead = t.ahead;
  if constexpr (S == Stage::ab2) {
    // The runs of consecutive active particles (Runs) that meet [m0, m1), each stepped over its
    // contiguous storage at once; the inactive ones are in no run, skipped as update() skips them.
    const Run* r = std::upper_bound(runs_.data(), runs_.data() + runs_.size(), m0,
                                    [](std::int64_t m, const Run& run) { return m < run.m + run.len; });
    for (const Run* const end = runs_.data() + runs_.size(); r != end && r->m < m1; ++r) {
      const std::int64_t from = std::max(r->m, m0), len = std::min(r->m + r->len, m1) - from;
      const std::int64_t m = from, i = r->i + (from - r->m);
      in.ab2_run<Predict>(i, len, ahead);
      std::int64_t k = 0;
#if defined(__AVX2__)
      for (; k + 4 <= len; k += 4) check_scan4<Predict>(in, scan, m + k, i + k, moved, ahead, t.leaving, wake);
#endif
      for (; k < len; ++k) {
        in.check<Predict>(i + k, moved, ahead);
        scan(m + k, i + k, t.leaving, wake);
      }
    }
  } else {
    for (std::int64_t m = m0; m < m1; ++m)
      if (in.update<S, Predict>(m, moved, ahead)) scan(m, in.awake[m], t.leaving, wake);
  }
  t.moved = moved;
  t.wake = wake;
  t.ahead = ahead;
}

void verlet_second_half(System& s, double dt, const FrontScan& scan, Scan& found) {
  const auto nm = static_cast<std::int64_t>(s.awake.size());
  const auto ng = static_cast<std::int64_t>(s.n_grains);
  const bool spin = s.has_spin;
  const std::int32_t* mv = s.awake.data();
#pragma omp parallel
  {
    std::vector<std::int32_t> leaving_l;
    bool wake_l = false;
#pragma omp for schedule(static) nowait
    for (std::int64_t m = 0; m < nm; ++m) {
      const auto i = mv[m];
      if (!s.active[i]) continue;
      s.v.col(i) += 0.5 * dt * s.a.col(i);
      if (spin && i < ng) s.w.col(i) += 0.5 * dt * s.alpha.col(i);
      scan(m, i, leaving_l, wake_l);
    }
#pragma omp critical
    {
      found.leaving.insert(found.leaving.end(), leaving_l.begin(), leaving_l.end());
      found.wake = found.wake || wake_l;
    }
  }
}

}  // namespace gj::dem
