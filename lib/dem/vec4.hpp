#pragma once
// The 3-vectors of the contact loop (pair_contact.hpp), and the few operations the contact law
// (contact.hpp, law_*.hpp) needs on them: dot, cross and lane-wise arithmetic.
//
// Built with AVX2 (the default where the build machine has it, CMakeLists.txt), a 3-vector is one
// 256-bit register, gj::dem::V4: lanes 0..2 hold x, y, z, lane 3 is zero. Each operation is the
// IEEE operation Eigen's Vector3d does, per component and in Eigen's order (a dot product is
// (a0 b0 + a1 b1) + a2 b2, a cross product Eigen's formula per component), so the law computes
// bitwise what it computes on Eigen vectors (tests/unit/test_kernels.cpp checks it), with one
// instruction where Eigen issues up to three. Elsewhere PairVec is Eigen's Vector3d.
// Loads and stores touch the three components only (the arrays hold 3-vectors back to back).
// X4 holds four 3-vectors with one register per component (X8 eight, with AVX-512), with
// arithmetic on them (x4::), for the loops that work on several at once (near_filter.hpp,
// contact4.hpp, kernels.hpp's wall links).
#include <cstdint>

#include <Eigen/Core>
#include <Eigen/Geometry>

#if defined(__AVX2__)
#include <immintrin.h>
#endif

namespace gj::dem {

// Eigen's 3-vectors, with the same free functions as V4.
inline double dot(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return a.dot(b); }
inline Eigen::Vector3d cross(const Eigen::Vector3d& a, const Eigen::Vector3d& b) { return a.cross(b); }
template <class V>
V zero_vector();
template <class V>
V load3(const double* p);  // p[0..2]
template <class V>
V load3_if(const double* p, bool on);  // load3(p) where `on`, else zero
template <>
inline Eigen::Vector3d zero_vector<Eigen::Vector3d>() { return Eigen::Vector3d::Zero(); }
template <>
inline Eigen::Vector3d load3<Eigen::Vector3d>(const double* p) { return Eigen::Map<const Eigen::Vector3d>(p); }
template <>
inline Eigen::Vector3d load3_if<Eigen::Vector3d>(const double* p, bool on) {
  return on ? Eigen::Vector3d(Eigen::Map<const Eigen::Vector3d>(p)) : Eigen::Vector3d::Zero();
}
inline void store3(double* p, const Eigen::Vector3d& v) { Eigen::Map<Eigen::Vector3d>{p} = v; }
// p[0..2], where p[3] is padding that may be overwritten (with anything)
inline void store_padded(double* p, const Eigen::Vector3d& v) { store3(p, v); }

#if defined(__AVX2__)
struct V4 {
  __m256d v;
};
inline V4 operator+(V4 a, V4 b) { return {_mm256_add_pd(a.v, b.v)}; }
inline V4 operator-(V4 a, V4 b) { return {_mm256_sub_pd(a.v, b.v)}; }
inline V4 operator-(V4 a) { return {_mm256_xor_pd(a.v, _mm256_set1_pd(-0.0))}; }  // (the sign flipped, as -x)
inline V4 operator*(double s, V4 a) { return {_mm256_mul_pd(_mm256_set1_pd(s), a.v)}; }
inline V4 operator*(V4 a, double s) { return {_mm256_mul_pd(a.v, _mm256_set1_pd(s))}; }
inline V4 operator/(V4 a, double s) { return {_mm256_div_pd(a.v, _mm256_set1_pd(s))}; }
inline V4& operator+=(V4& a, V4 b) { return a = a + b; }
inline V4& operator-=(V4& a, V4 b) { return a = a - b; }
inline V4& operator*=(V4& a, double s) { return a = a * s; }
// (a0 b0 + a1 b1) + a2 b2, as Eigen's Vector3d::dot.
inline double dot(V4 a, V4 b) {
  const __m256d p = _mm256_mul_pd(a.v, b.v);
  const __m128d lo = _mm256_castpd256_pd128(p);
  const __m128d s01 = _mm_add_sd(lo, _mm_unpackhi_pd(lo, lo));
  return _mm_cvtsd_f64(_mm_add_sd(s01, _mm256_extractf128_pd(p, 1)));
}
// (a1 b2 - a2 b1, a2 b0 - a0 b2, a0 b1 - a1 b0), as Eigen's cross: c = a * yzx(b) - yzx(a) * b
// holds (z, x, y) in lanes 0..2, and yzx(c) puts them in place.
inline V4 cross(V4 a, V4 b) {
  constexpr int kYzx = _MM_SHUFFLE(3, 0, 2, 1);
  const __m256d c = _mm256_sub_pd(_mm256_mul_pd(a.v, _mm256_permute4x64_pd(b.v, kYzx)),
                                  _mm256_mul_pd(_mm256_permute4x64_pd(a.v, kYzx), b.v));
  return {_mm256_permute4x64_pd(c, kYzx)};
}
template <>
inline V4 zero_vector<V4>() { return {_mm256_setzero_pd()}; }
// (a masked load: p[3] is not read)
template <>
inline V4 load3<V4>(const double* p) {
  return {_mm256_maskload_pd(p, _mm256_set_epi64x(0, -1, -1, -1))};
}
// (without a branch: no lane is read where off, so p need not hold anything meaningful then; a
// branch on a slot's flag is mispredicted whenever a contact starts)
template <>
inline V4 load3_if<V4>(const double* p, bool on) {
  const __m256i lanes = _mm256_and_si256(_mm256_set1_epi64x(-static_cast<std::int64_t>(on)), _mm256_set_epi64x(0, -1, -1, -1));
  return {_mm256_maskload_pd(p, lanes)};
}
inline void store3(double* p, V4 a) {
  _mm_storeu_pd(p, _mm256_castpd256_pd128(a.v));
  _mm_store_sd(p + 2, _mm256_extractf128_pd(a.v, 1));
}
inline void store_padded(double* p, V4 a) { _mm256_storeu_pd(p, a.v); }  // (p[3] gets lane 3)
using PairVec = V4;

// x, y and z of several 3-vectors, one register each (lane l: vector l): X4 holds four (AVX2),
// X8 eight (AVX-512, where the build has it).
// Reg<N>: the register of N doubles.
template <int N>
struct LaneRegister;
template <>
struct LaneRegister<4> {
  using type = __m256d;
};
template <int N>
using Reg = typename LaneRegister<N>::type;
template <int N>
struct Lanes3 {
  Reg<N> x, y, z;
};
using X4 = Lanes3<4>;
// Four V4 (x, y, z, -) into X4, and back (lane 3 of each V4 out is not meaningful).
[[gnu::always_inline]] inline X4 transpose(V4 a, V4 b, V4 c, V4 d) {
  const __m256d t0 = _mm256_unpacklo_pd(a.v, b.v), t1 = _mm256_unpackhi_pd(a.v, b.v);
  const __m256d t2 = _mm256_unpacklo_pd(c.v, d.v), t3 = _mm256_unpackhi_pd(c.v, d.v);
  return {_mm256_permute2f128_pd(t0, t2, 0x20), _mm256_permute2f128_pd(t1, t3, 0x20),
          _mm256_permute2f128_pd(t0, t2, 0x31)};
}
// N V4, v[0] in lane 0, into Lanes3<N>; and back.
template <int N>
Lanes3<N> to_lanes(const V4* v);
template <>
inline X4 to_lanes<4>(const V4* v) { return transpose(v[0], v[1], v[2], v[3]); }
[[gnu::always_inline]] inline void from_lanes(const X4& s, V4* out) {
  const __m256d t0 = _mm256_unpacklo_pd(s.x, s.y), t1 = _mm256_unpackhi_pd(s.x, s.y);
  const __m256d t2 = _mm256_unpacklo_pd(s.z, s.z), t3 = _mm256_unpackhi_pd(s.z, s.z);
  out[0].v = _mm256_permute2f128_pd(t0, t2, 0x20);
  out[1].v = _mm256_permute2f128_pd(t1, t3, 0x20);
  out[2].v = _mm256_permute2f128_pd(t0, t2, 0x31);
  out[3].v = _mm256_permute2f128_pd(t1, t3, 0x31);
}

// kLanes: the widest register of lanes the build has, what the loops over contacts and links take
// at once (pair_contact.hpp's slot_contacts4, WallForces::links): eight where the file is built
// with AVX-512 (GRANJET_AVX512, CMakeLists.txt), four with AVX2. (Not inline: each file keeps
// its own, since the files built with AVX-512 and the others differ in it.)
#if defined(__AVX512F__)
template <>
struct LaneRegister<8> {
  using type = __m512d;
};
using X8 = Lanes3<8>;
// Two 256-bit halves joined into one 512-bit register, and its halves taken apart, by shuffles
// (GCC 12's _mm512_insertf64x4 and _mm512_extractf64x4_pd warn falsely of an uninitialized
// value, GCC bug 105593).
[[gnu::always_inline]] inline __m512d join_halves(__m256d lo, __m256d hi) {
  return __builtin_shufflevector(lo, hi, 0, 1, 2, 3, 4, 5, 6, 7);
}
[[gnu::always_inline]] inline __m256d low_half(__m512d a) { return __builtin_shufflevector(a, a, 0, 1, 2, 3); }
[[gnu::always_inline]] inline __m256d high_half(__m512d a) { return __builtin_shufflevector(a, a, 4, 5, 6, 7); }
template <>
[[gnu::always_inline]] inline X8 to_lanes<8>(const V4* v) {
  const X4 lo = transpose(v[0], v[1], v[2], v[3]), hi = transpose(v[4], v[5], v[6], v[7]);
  return {join_halves(lo.x, hi.x), join_halves(lo.y, hi.y), join_halves(lo.z, hi.z)};
}
[[gnu::always_inline]] inline void from_lanes(const X8& s, V4* out) {
  from_lanes(X4{low_half(s.x), low_half(s.y), low_half(s.z)}, out);
  from_lanes(X4{high_half(s.x), high_half(s.y), high_half(s.z)}, out + 4);
}
constexpr int kLanes = 8;
#else
constexpr int kLanes = 4;
#endif

// Arithmetic on registers of lanes (__m256d, or __m512d with AVX-512) and on Lanes3, each lane
// the IEEE operation of V4's (contact4.hpp, kernels.hpp). A comparison gives a mask (a register
// itself for __m256d, one bit per lane for __m512d), which blend() reads.
namespace x4 {
inline __m256d add(__m256d a, __m256d b) { return _mm256_add_pd(a, b); }
inline __m256d sub(__m256d a, __m256d b) { return _mm256_sub_pd(a, b); }
inline __m256d mul(__m256d a, __m256d b) { return _mm256_mul_pd(a, b); }
inline __m256d div(__m256d a, __m256d b) { return _mm256_div_pd(a, b); }
inline __m256d sqrt(__m256d a) { return _mm256_sqrt_pd(a); }
inline __m256d max(__m256d a, __m256d b) { return _mm256_max_pd(a, b); }  // (b where either is NaN)
inline __m256d negate(__m256d a) { return _mm256_xor_pd(a, _mm256_set1_pd(-0.0)); }
inline __m256d greater(__m256d a, __m256d b) { return _mm256_cmp_pd(a, b, _CMP_GT_OQ); }
inline __m256d blend(__m256d mask, __m256d no, __m256d yes) { return _mm256_blendv_pd(no, yes, mask); }
template <int N>
Reg<N> broadcast(double a);
template <>
inline __m256d broadcast<4>(double a) { return _mm256_set1_pd(a); }
template <int N>
Reg<N> load(const double* p);  // p[0 .. N), unaligned
template <>
inline __m256d load<4>(const double* p) { return _mm256_loadu_pd(p); }
#if defined(__AVX512F__)
inline __m512d add(__m512d a, __m512d b) { return _mm512_add_pd(a, b); }
inline __m512d sub(__m512d a, __m512d b) { return _mm512_sub_pd(a, b); }
inline __m512d mul(__m512d a, __m512d b) { return _mm512_mul_pd(a, b); }
inline __m512d div(__m512d a, __m512d b) { return _mm512_div_pd(a, b); }
// (sqrt and max in their masked form, every lane kept: the plain intrinsics are the same
// instruction, but GCC 12 warns falsely of an uninitialized value in them, GCC bug 105593)
inline __m512d sqrt(__m512d a) { return _mm512_mask_sqrt_pd(a, 0xff, a); }
inline __m512d max(__m512d a, __m512d b) { return _mm512_mask_max_pd(b, 0xff, a, b); }  // (b where either is NaN)
inline __m512d negate(__m512d a) {
  return _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(a), _mm512_set1_epi64(INT64_MIN)));
}
inline __mmask8 greater(__m512d a, __m512d b) { return _mm512_cmp_pd_mask(a, b, _CMP_GT_OQ); }
inline __m512d blend(__mmask8 mask, __m512d no, __m512d yes) { return _mm512_mask_blend_pd(mask, no, yes); }
template <>
inline __m512d broadcast<8>(double a) { return _mm512_set1_pd(a); }
template <>
inline __m512d load<8>(const double* p) { return _mm512_loadu_pd(p); }
#endif
template <int N>
Lanes3<N> add(const Lanes3<N>& a, const Lanes3<N>& b) {
  return {add(a.x, b.x), add(a.y, b.y), add(a.z, b.z)};
}
template <int N>
Lanes3<N> sub(const Lanes3<N>& a, const Lanes3<N>& b) {
  return {sub(a.x, b.x), sub(a.y, b.y), sub(a.z, b.z)};
}
template <int N>
Lanes3<N> mul(Reg<N> s, const Lanes3<N>& a) {
  return {mul(s, a.x), mul(s, a.y), mul(s, a.z)};
}
template <class M, int N>
Lanes3<N> choose(M mask, const Lanes3<N>& yes, const Lanes3<N>& no) {
  return {blend(mask, no.x, yes.x), blend(mask, no.y, yes.y), blend(mask, no.z, yes.z)};
}
// (a0 b0 + a1 b1) + a2 b2, as dot() on V4
template <int N>
Reg<N> dot(const Lanes3<N>& a, const Lanes3<N>& b) {
  return add(add(mul(a.x, b.x), mul(a.y, b.y)), mul(a.z, b.z));
}
// (a1 b2 - a2 b1, a2 b0 - a0 b2, a0 b1 - a1 b0), as cross() on V4
template <int N>
Lanes3<N> cross(const Lanes3<N>& a, const Lanes3<N>& b) {
  return {sub(mul(a.y, b.z), mul(a.z, b.y)), sub(mul(a.z, b.x), mul(a.x, b.z)), sub(mul(a.x, b.y), mul(a.y, b.x))};
}
}  // namespace x4

#else
using PairVec = Eigen::Vector3d;
#endif

}  // namespace gj::dem
