#pragma once
// The distance filter of the force pass: which slots of the pair list are within contact
// distance, over a range of slots at once, without a branch per slot (four slots at a time
// with AVX2, eight where the file is built with AVX-512).
#include <array>
#include <cstdint>
#include <cstring>

#include "dem/pass_view.hpp"
#include "dem/vec4.hpp"

namespace gj::dem {

// Slots are visited in two passes. list_near() tests the distance of every slot in [k0, k1)
// (row_of: each slot's row, grain i), without a branch: the slots within contact distance are
// written to `listed` (in slot order; it needs room for k1 - k0 entries, each slot's written
// at or before its own place), the others' flags cleared (a pair that was touching then has
// its flag cleared; its other slot state is left as it is, no longer meaningful, System). A
// listed slot keeps its flag, which pair_contact() reads (pair_contact.hpp). Returns how many
// were listed. (No branch on the test, which few slots pass, at random: a branch would be
// mispredicted often, docs/PERFORMANCE.md "The pair list"; four or eight slots are tested at
// once, tests/unit/test_kernels.cpp.) The distance is that of pair_contact(): r2 = dot(r_ij, r_ij), r_ij = x_i - x_j.
template <class Law>
inline std::int32_t list_near(const PassView& s, const std::int32_t* row_of, std::int32_t k0, std::int32_t k1,
                              std::int32_t* listed) {
  std::int32_t n_near = 0;
  std::int32_t k = k0;
#if defined(__AVX2__)
  // per mask of four lanes: the byte shuffle that packs the kept 32-bit lanes first, and the
  // bytes of the kept lanes
  alignas(16) static constexpr std::array<std::array<std::int8_t, 16>, 16> pack = [] {
    std::array<std::array<std::int8_t, 16>, 16> t{};
    for (int mask = 0; mask < 16; ++mask) {
      int o = 0;
      for (int l = 0; l < 4; ++l)
        if (mask >> l & 1) {
          for (int b = 0; b < 4; ++b) t[mask][4 * o + b] = static_cast<std::int8_t>(4 * l + b);
          ++o;
        }
      for (; o < 4; ++o)
        for (int b = 0; b < 4; ++b) t[mask][4 * o + b] = -1;
    }
    return t;
  }();
  static constexpr std::array<std::uint32_t, 16> keep = [] {
    std::array<std::uint32_t, 16> t{};
    for (int mask = 0; mask < 16; ++mask)
      for (int l = 0; l < 4; ++l)
        if (mask >> l & 1) t[mask] |= 0xffu << (8 * l);
    return t;
  }();
  const double* x = s.x;
  const __m256d touch2 = _mm256_set1_pd(Law::range2), zero = _mm256_setzero_pd();
  // r_ij of slot kk squared lane by lane
  const auto sq = [&](std::int32_t kk) {
    const __m256d r = _mm256_sub_pd(load3<V4>(x + 3 * static_cast<std::int64_t>(row_of[kk])).v,
                                    load3<V4>(x + 3 * static_cast<std::int64_t>(s.partner[kk])).v);
    return _mm256_mul_pd(r, r);
  };
  // the squared distances of slots kk .. kk + 3, as dot(): (x^2 + y^2) + z^2
  const auto q4 = [&](std::int32_t kk) {
    const X4 sq4 = transpose(V4{sq(kk)}, V4{sq(kk + 1)}, V4{sq(kk + 2)}, V4{sq(kk + 3)});
    return _mm256_add_pd(_mm256_add_pd(sq4.x, sq4.y), sq4.z);
  };
#if defined(__AVX512F__)
  // Eight slots at a time where the file is built with AVX-512: one comparison of eight
  // distances into a mask, the kept slots packed by a compress (the same test, so the same list).
  static constexpr std::array<std::uint64_t, 256> keep8 = [] {
    std::array<std::uint64_t, 256> t{};
    for (int mask = 0; mask < 256; ++mask)
      for (int l = 0; l < 8; ++l)
        if (mask >> l & 1) t[mask] |= std::uint64_t{0xff} << (8 * l);
    return t;
  }();
  const __m512d touch2_8 = _mm512_set1_pd(Law::range2), zero8 = _mm512_setzero_pd();
  // the slots' numbers in lanes 0-7 (lanes 8-15 are never kept); the low half is taken by a
  // shuffle, as in join_halves (vec4.hpp)
  using I16 = std::int32_t __attribute__((vector_size(64)));
  using I8 = std::int32_t __attribute__((vector_size(32)));
  I16 kv8 = I16{0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15} + k0;
  for (; k + 8 <= k1; k += 8, kv8 += 8) {
    const __m512d q = join_halves(q4(k), q4(k + 4));
    // within: !(q >= range2) && q != 0, as below
    const __mmask8 in = _mm512_mask_cmp_pd_mask(_mm512_cmp_pd_mask(q, touch2_8, _CMP_NGE_UQ), q, zero8, _CMP_NEQ_UQ);
    const I16 packed = reinterpret_cast<I16>(_mm512_maskz_compress_epi32(in, reinterpret_cast<__m512i>(kv8)));
    const I8 low = __builtin_shufflevector(packed, packed, 0, 1, 2, 3, 4, 5, 6, 7);
    _mm256_storeu_si256(reinterpret_cast<__m256i*>(listed + n_near), reinterpret_cast<__m256i>(low));
    n_near += __builtin_popcount(static_cast<unsigned>(in));
    std::uint64_t t;
    std::memcpy(&t, s.touching + k, 8);
    t &= keep8[in];
    std::memcpy(s.touching + k, &t, 8);
  }
#endif
  const __m128i four = _mm_set1_epi32(4);
  for (__m128i kv = _mm_add_epi32(_mm_set1_epi32(k), _mm_setr_epi32(0, 1, 2, 3)); k + 4 <= k1;
       k += 4, kv = _mm_add_epi32(kv, four)) {
    const __m256d q = q4(k);
    // within: !(q >= range2) && q != 0 (NaN goes on to contact(), as it always did)
    const int in = _mm256_movemask_pd(
        _mm256_andnot_pd(_mm256_cmp_pd(q, touch2, _CMP_GE_OQ), _mm256_cmp_pd(q, zero, _CMP_NEQ_UQ)));
    _mm_storeu_si128(reinterpret_cast<__m128i*>(listed + n_near),
                     _mm_shuffle_epi8(kv, _mm_load_si128(reinterpret_cast<const __m128i*>(pack[in].data()))));
    n_near += __builtin_popcount(static_cast<unsigned>(in));
    std::uint32_t t;
    std::memcpy(&t, s.touching + k, 4);
    t &= keep[in];
    std::memcpy(s.touching + k, &t, 4);
  }
#endif
  for (; k < k1; ++k) {
    const PairVec r = get(s.x, row_of[k]) - get(s.x, s.partner[k]);
    const double q = dot(r, r);
    const bool in = !(q >= Law::range2) && q != 0.0;
    listed[n_near] = k;
    n_near += in;
    s.touching[k] = static_cast<char>(s.touching[k] & -static_cast<int>(in));
  }
  return n_near;
}

}  // namespace gj::dem
