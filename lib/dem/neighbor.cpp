#include "dem/neighbor.hpp"

#include "core/threads.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <limits>

#if defined(__AVX2__)
#include <immintrin.h>
#endif


namespace gj::dem {

namespace {

#if defined(__AVX2__)
// For each mask of four lanes, the 32-bit lanes of the kept pairs (i, j) packed first (the pair
// search's compress, a permutation of eight 32-bit lanes).
alignas(32) constexpr std::array<std::array<std::int32_t, 8>, 16> kPackPairs = [] {
  std::array<std::array<std::int32_t, 8>, 16> p{};
  for (int mask = 0; mask < 16; ++mask) {
    int o = 0;
    for (int l = 0; l < 4; ++l)
      if (mask >> l & 1) p[mask][2 * o] = 2 * l, p[mask][2 * o + 1] = 2 * l + 1, ++o;
  }
  return p;
}();
#endif

using Rows = std::vector<std::vector<std::int32_t>>;

// The candidate block of one cell in the pair search (build_cell_list): positions by component
// and indices, `len` candidates, then four that no distance test passes (an infinite position:
// an infinite or NaN square).
struct Block {
  std::vector<double> x, y, z;
  std::vector<std::int32_t> j;
  std::int64_t len = 0;
};

// The pairs (i, j) of candidates j = b.j[k0 .. b.len) closer to (xi, yi, zi) than sqrt(c2), not
// both wall particles (index ng32 and above), written from dst on; returns how many. dst needs
// room for b.len - k0 + 4 pairs (the vector loop stores four at a time). No branch on the
// comparison, which most candidates fail at random: every candidate is written, and kept (the
// count advances) only when it is a pair.
std::size_t pairs_in_block(const Block& b, std::int32_t k0, std::int32_t i, double xi, double yi, double zi,
                           std::int32_t ng32, double c2, std::array<std::int32_t, 2>* dst) {
  const bool wall_i = i >= ng32;
  const auto k1 = static_cast<std::int32_t>(b.len);
  std::size_t n_found = 0;
  std::int32_t k = k0;
#if defined(__AVX2__)
  const __m256d xi0 = _mm256_set1_pd(xi), xi1 = _mm256_set1_pd(yi), xi2 = _mm256_set1_pd(zi), cut2 = _mm256_set1_pd(c2);
  const __m128i iv = _mm_set1_epi32(i), last_grain = _mm_set1_epi32(ng32 - 1);
  const __m128i keep_wall = wall_i ? _mm_set1_epi32(-1) : _mm_setzero_si128();
  for (; k < k1; k += 4) {  // (the padding lets the last four run past len)
    const __m256d d0 = _mm256_sub_pd(xi0, _mm256_loadu_pd(b.x.data() + k));
    const __m256d d1 = _mm256_sub_pd(xi1, _mm256_loadu_pd(b.y.data() + k));
    const __m256d d2 = _mm256_sub_pd(xi2, _mm256_loadu_pd(b.z.data() + k));
    const __m256d q =  // (d0^2 + d1^2) + d2^2, as below
        _mm256_add_pd(_mm256_add_pd(_mm256_mul_pd(d0, d0), _mm256_mul_pd(d1, d1)), _mm256_mul_pd(d2, d2));
    const __m128i j = _mm_loadu_si128(reinterpret_cast<const __m128i*>(b.j.data() + k));
    // wall-wall: i and j both beyond the grains
    const __m128i ww = _mm_and_si128(keep_wall, _mm_cmpgt_epi32(j, last_grain));
    const int near =
        _mm256_movemask_pd(_mm256_cmp_pd(q, cut2, _CMP_LT_OQ)) & ~_mm_movemask_ps(_mm_castsi128_ps(ww)) & 0xf;
    const __m256i ij = _mm256_setr_m128i(_mm_unpacklo_epi32(iv, j), _mm_unpackhi_epi32(iv, j));
    const __m256i packed =
        _mm256_permutevar8x32_epi32(ij, _mm256_load_si256(reinterpret_cast<const __m256i*>(kPackPairs[near].data())));
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(dst + n_found), packed);
    n_found += static_cast<std::size_t>(__builtin_popcount(static_cast<unsigned>(near)));
  }
#endif
  for (; k < k1; ++k) {  // (without AVX2, one at a time)
    const std::int32_t j = b.j[k];
    const double d0 = xi - b.x[k], d1 = yi - b.y[k], d2 = zi - b.z[k];
    dst[n_found] = {i, j};
    n_found += static_cast<std::size_t>((d0 * d0 + d1 * d1 + d2 * d2 < c2) & !(wall_i & (j >= ng32)));
  }
  return n_found;
}

void reverse_index(PairList& list);
void fill_reverse(PairList& list);

// CSR from per-particle rows (sorted here), and the reverse index by counting sort over partners
// (slots ascend, hence owners ascend within each partner's group).
void finish(PairList& list, Rows&& rows) {
  const std::size_t n = rows.size();
  list.start.assign(n + 1, 0);
  for (std::size_t i = 0; i < n; ++i) list.start[i + 1] = list.start[i] + static_cast<std::int32_t>(rows[i].size());
  list.partner.resize(list.start.back());
  for (std::size_t i = 0; i < n; ++i) {
    std::sort(rows[i].begin(), rows[i].end());
    std::copy(rows[i].begin(), rows[i].end(), list.partner.begin() + list.start[i]);
  }
  reverse_index(list);
}

// rslot from rstart (the partners' counts, summed).
void fill_reverse(PairList& list) {
  list.rslot.resize(list.partner.size());
  std::vector<std::int32_t> fill(list.rstart.begin(), list.rstart.end() - 1);
  for (std::size_t k = 0; k < list.partner.size(); ++k) list.rslot[fill[list.partner[k]]++] = static_cast<std::int32_t>(k);
}

void reverse_index(PairList& list) {
  const std::size_t n = list.start.size() - 1;
  list.rstart.assign(n + 1, 0);
  for (auto j : list.partner) ++list.rstart[j + 1];
  for (std::size_t j = 0; j < n; ++j) list.rstart[j + 1] += list.rstart[j];
  fill_reverse(list);
}

}  // namespace

PairList build_brute_force(const Eigen::Matrix3Xd& x, const std::vector<char>& active,
                           Eigen::Index n_grains, double cutoff) {
  const Eigen::Index n = x.cols();
  Rows rows(n);
  const double c2 = cutoff * cutoff;
  for (Eigen::Index i = 0; i < std::min(n, n_grains); ++i) {
    if (!active[i]) continue;
    for (Eigen::Index j = i + 1; j < n; ++j)
      if (active[j] && (x.col(i) - x.col(j)).squaredNorm() < c2) rows[i].push_back(static_cast<std::int32_t>(j));
  }
  PairList list;
  list.cutoff = cutoff;
  list.x_ref = x;
  finish(list, std::move(rows));
  return list;
}

PairList list_of_pairs(Eigen::Index n, std::span<const std::array<std::int32_t, 2>> pairs) {
  PairList list;
  list.start.assign(static_cast<std::size_t>(n) + 1, 0);
  for (const auto& pr : pairs) ++list.start[pr[0] + 1];
  for (Eigen::Index i = 0; i < n; ++i) list.start[i + 1] += list.start[i];
  list.partner.resize(pairs.size());
  std::vector<std::int32_t> fill(list.start.begin(), list.start.end() - 1);
  for (const auto& pr : pairs) list.partner[fill[pr[0]]++] = pr[1];
  return list;
}

std::vector<std::int32_t> members_of(const std::vector<char>& flags) {
  std::vector<std::int32_t> m;
  for (std::size_t i = 0; i < flags.size(); ++i)
    if (flags[i]) m.push_back(static_cast<std::int32_t>(i));
  return m;
}

PairList build_cell_list(const Eigen::Matrix3Xd& x, const std::vector<char>& active,
                         Eigen::Index n_grains, double cutoff) {
  return build_cell_list(x, members_of(active), n_grains, cutoff);
}

PairList build_cell_list(const Eigen::Matrix3Xd& x, const std::vector<std::int32_t>& members,
                         Eigen::Index n_grains, double cutoff, Eigen::Matrix3Xd reuse) {
  const Eigen::Index n = x.cols();
  PairList list;
  list.cutoff = cutoff;
  list.x_ref = std::move(reuse);
  list.x_ref.resize(3, n);  // (a no-op at the same size)
  if (members.empty()) {
    finish(list, Rows(n));
    return list;
  }

  // The reference positions, and the box, which follows the listed particles (each thread's box
  // of its part, then theirs: the same box, min and max being exact).
  const auto n_members = static_cast<std::int64_t>(members.size());
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
#pragma omp parallel
  {
    Eigen::Vector3d lo_t = lo, hi_t = hi;
#pragma omp for schedule(static) nowait
    for (std::int64_t m = 0; m < n_members; ++m) {
      const auto i = members[m];
      list.x_ref.col(i) = x.col(i);
      lo_t = lo_t.cwiseMin(x.col(i));
      hi_t = hi_t.cwiseMax(x.col(i));
    }
#pragma omp critical
    {
      lo = lo.cwiseMin(lo_t);
      hi = hi.cwiseMax(hi_t);
    }
  }
  // Cells at least `cutoff` wide, widened when they would far outnumber the particles (a few
  // grains far away from the rest).
  double cell = cutoff;
  std::array<std::int64_t, 3> dims{};
  for (;;) {
    // Clamped in floating point before the cast (positions far apart, or not finite, would
    // overflow it); the product then fits easily in 64 bits.
    // A non-finite extent gets one cell (every pair is still checked).
    for (int c = 0; c < 3; ++c) {
      const double e = (hi[c] - lo[c]) / cell;
      dims[c] = std::isfinite(e) ? 1 + static_cast<std::int64_t>(std::min(e, 1e6)) : 1;
    }
    if (dims[0] * dims[1] * dims[2] <= 8 * n_members + 4096) break;
    cell *= 1.5;
  }
  const double inv_cell = 1.0 / cell;
  auto coord = [&](Eigen::Index i, int c) {
    const double u = (x(c, i) - lo[c]) * inv_cell;  // >= 0; NaN goes to the last cell
    return u < static_cast<double>(dims[c] - 1) ? static_cast<std::int64_t>(u) : dims[c] - 1;
  };
  auto cell_index = [&](std::int64_t cx, std::int64_t cy, std::int64_t cz) { return (cz * dims[1] + cy) * dims[0] + cx; };

  // Counting sort of the members into cells (ascending index within a cell).
  const std::int64_t n_cells = dims[0] * dims[1] * dims[2];
  std::vector<std::int32_t> cell_start(n_cells + 1, 0);
  std::vector<std::int64_t> cell_of(members.size());
  for (std::size_t m = 0; m < members.size(); ++m) {
    const auto i = members[m];
    cell_of[m] = cell_index(coord(i, 0), coord(i, 1), coord(i, 2));
    ++cell_start[cell_of[m] + 1];
  }
  for (std::int64_t c = 0; c < n_cells; ++c) cell_start[c + 1] += cell_start[c];
  std::vector<std::int32_t> in_cell(members.size() + 3);  // (+ 3: what the candidate blocks' copies may read, below)
  std::vector<std::int64_t> sorted_cell(members.size());  // the cell of in_cell[a]
  {
    std::vector<std::int32_t> fill(cell_start.begin(), cell_start.end() - 1);
    for (std::size_t m = 0; m < members.size(); ++m) {
      const auto a = fill[cell_of[m]]++;
      in_cell[a] = members[m];
      sorted_cell[a] = cell_of[m];
    }
  }

  // Each pair of cells is visited once: a particle looks at the members after it in its own cell
  // and at the 13 cells "ahead" of its own (a half of the 26 around it: +z, or the same z and
  // +y, or the same z and y and +x), so each pair of members is tested once, by whichever comes
  // first in cell order. Wall-wall pairs are skipped. The pairs found go to row min(i, j) (i < j
  // in the list), each row's partners ascending (sorted after the search).
  // The pair set is exactly that of testing every j > i: the squared distance is the same
  // whichever of the two is first (d and -d square alike).
  // The members in cell order are split into one contiguous range per thread, each writing its
  // pairs into its own buffer. All members of a cell test the same candidates, so each cell's
  // are copied once, its own members first and then those of the 13 cells ahead, into one
  // candidate block (positions by component, and indices): every member then tests the block
  // from just after itself to its end in one loop, four candidates at a time with AVX2, not in
  // five short loops over the ranges of cells (docs/PERFORMANCE.md, "The pair list").
  const auto ng32 = static_cast<std::int32_t>(n_grains);
  const double c2 = cutoff * cutoff;
  const auto n_sorted = static_cast<std::int64_t>(members.size());
  std::vector<std::vector<std::array<std::int32_t, 2>>> buffers;
  // The members' positions in cell order, with room for the blocks' copies to read up to three
  // entries beyond the last.
  std::vector<double> sx(members.size() + 3), sy(members.size() + 3), sz(members.size() + 3);
#pragma omp parallel
  {
    const Team team = this_team();
    const int threads = team.size, t = team.me;
    const std::int64_t a0 = n_sorted * t / threads, a1 = n_sorted * (t + 1) / threads;
    for (std::int64_t a = a0; a < a1; ++a) sx[a] = x(0, in_cell[a]), sy[a] = x(1, in_cell[a]), sz[a] = x(2, in_cell[a]);
#pragma omp single
    buffers.resize(threads);  // implicit barrier (every thread's positions copied)
    auto& out = buffers[t];
    out.resize(static_cast<std::size_t>(a1 - a0) * 4 + 64);
    std::size_t len = 0;
    Block block;  // the current cell's
    std::int64_t block_cell = -1;
    auto fill_block = [&](std::int64_t c) {
      std::array<std::array<std::int64_t, 2>, 5> ranges{};
      int n_ranges = 0;
      const std::int64_t cx = c % dims[0], cy = (c / dims[0]) % dims[1], cz = c / (dims[0] * dims[1]);
      // its own cell, and the next cell along x
      ranges[n_ranges++] = {cell_start[c], cell_start[cx + 1 < dims[0] ? c + 2 : c + 1]};
      // the rows of x cells ahead: (y + 1, z), then (y - 1 .. y + 1, z + 1)
      auto row = [&](std::int64_t y, std::int64_t z) {
        if (y < 0 || y >= dims[1] || z >= dims[2]) return;
        const auto x0 = cell_index(std::max<std::int64_t>(cx - 1, 0), y, z);
        const auto x1 = cell_index(std::min(cx + 1, dims[0] - 1), y, z);
        ranges[n_ranges++] = {cell_start[x0], cell_start[x1 + 1]};
      };
      row(cy + 1, cz);
      for (std::int64_t y = cy - 1; y <= cy + 1; ++y) row(y, cz + 1);
      std::int64_t total = 0;
      for (int r = 0; r < n_ranges; ++r) total += ranges[r][1] - ranges[r][0];
      if (static_cast<std::int64_t>(block.j.size()) < total + 7) {  // (+ 3: the copies' overrun, + 4: the padding)
        const auto size = static_cast<std::size_t>(2 * total + 64);
        block.x.resize(size), block.y.resize(size), block.z.resize(size), block.j.resize(size);
      }
      // Four at a time (fixed-size copies, which compile to vector moves, where a call of
      // memmove per short range costs more): a range's last four may carry up to three entries
      // beyond it, which the next range or the padding then overwrites.
      std::int64_t o = 0;
      for (int r = 0; r < n_ranges; ++r) {
        const auto [k0, k1] = ranges[r];
        for (std::int64_t k = k0, b = o; k < k1; k += 4, b += 4) {
          std::memcpy(block.x.data() + b, sx.data() + k, 4 * sizeof(double));
          std::memcpy(block.y.data() + b, sy.data() + k, 4 * sizeof(double));
          std::memcpy(block.z.data() + b, sz.data() + k, 4 * sizeof(double));
          std::memcpy(block.j.data() + b, in_cell.data() + k, 4 * sizeof(std::int32_t));
        }
        o += k1 - k0;
      }
      const double far = std::numeric_limits<double>::infinity();
      for (int p = 0; p < 4; ++p) block.x[o + p] = block.y[o + p] = block.z[o + p] = far, block.j[o + p] = 0;
      block_cell = c;
      block.len = total;
    };
    for (std::int64_t a = a0; a < a1; ++a) {
      const std::int64_t c = sorted_cell[a];
      if (c != block_cell) fill_block(c);
      // the candidates after a: from its place in its own cell to the block's end
      const auto k0 = static_cast<std::int32_t>(a - cell_start[c] + 1);
      const auto room = static_cast<std::size_t>(block.len - k0) + 4;
      if (len + room > out.size()) out.resize(2 * out.size() + room);
      len += pairs_in_block(block, k0, in_cell[a], sx[a], sy[a], sz[a], ng32, c2, out.data() + len);
    }
    out.resize(len);
  }

  // The pairs as (min, max); then ordered by partner (a counting sort), so that the counting
  // sort into rows, which keeps each row's pairs in the order it meets them, leaves every row's
  // partners ascending.
  std::vector<std::array<std::int32_t, 2>> pairs = std::move(buffers[0]);
  for (std::size_t t = 1; t < buffers.size(); ++t) pairs.insert(pairs.end(), buffers[t].begin(), buffers[t].end());
  std::vector<std::int32_t> at(static_cast<std::size_t>(n) + 1, 0);
  for (auto& pr : pairs) {
    const std::int32_t first = std::min(pr[0], pr[1]), second = std::max(pr[0], pr[1]);
    pr = {first, second};
    ++at[second + 1];
  }
  for (Eigen::Index j = 0; j < n; ++j) at[j + 1] += at[j];
  std::vector<std::array<std::int32_t, 2>> by_partner(pairs.size());
  for (const auto& pr : pairs) by_partner[at[pr[1]]++] = pr;
  {
    PairList rows = list_of_pairs(n, by_partner);
    list.start = std::move(rows.start);
    list.partner = std::move(rows.partner);
  }
  // The reverse index's starts are the partners' sums above: at[j] is now where j's pairs end.
  list.rstart.resize(static_cast<std::size_t>(n) + 1);
  list.rstart[0] = 0;
  std::copy(at.begin(), at.end() - 1, list.rstart.begin() + 1);
  fill_reverse(list);
  return list;
}

}  // namespace gj::dem
