// The packet path eight rays wide. This file alone is compiled with -mavx2
// (and no FMA: -ffp-contract=off as all of rt_core), and World calls it only
// where lanes::avx2_available(). Its lane type lives in an anonymous
// namespace, so every template instantiated here has internal linkage and
// no AVX code can stand in for a function the SSE files share.

#include <immintrin.h>

#include "core/lanes.h"

namespace rt::lanes {
namespace {

struct F8 {
  __m256 v;
  static constexpr int kWidth = 8;
  static F8 splat(float x) { return {_mm256_set1_ps(x)}; }
  static F8 zero() { return {_mm256_setzero_ps()}; }
  static F8 all_ones() { return {_mm256_castsi256_ps(_mm256_set1_epi32(-1))}; }
  static F8 index(std::int32_t k) { return {_mm256_castsi256_ps(_mm256_set1_epi32(k))}; }
  friend F8 operator+(F8 a, F8 b) { return {_mm256_add_ps(a.v, b.v)}; }
  friend F8 operator-(F8 a, F8 b) { return {_mm256_sub_ps(a.v, b.v)}; }
  friend F8 operator*(F8 a, F8 b) { return {_mm256_mul_ps(a.v, b.v)}; }
  friend F8 operator/(F8 a, F8 b) { return {_mm256_div_ps(a.v, b.v)}; }
  friend F8 operator&(F8 a, F8 b) { return {_mm256_and_ps(a.v, b.v)}; }
  friend F8 operator|(F8 a, F8 b) { return {_mm256_or_ps(a.v, b.v)}; }
  friend F8 operator^(F8 a, F8 b) { return {_mm256_xor_ps(a.v, b.v)}; }
  friend F8 andnot(F8 a, F8 b) { return {_mm256_andnot_ps(a.v, b.v)}; }
  // vminps / vmaxps: the second operand when either is NaN, as minps / maxps.
  friend F8 min(F8 a, F8 b) { return {_mm256_min_ps(a.v, b.v)}; }
  friend F8 max(F8 a, F8 b) { return {_mm256_max_ps(a.v, b.v)}; }
  friend F8 sqrt(F8 a) { return {_mm256_sqrt_ps(a.v)}; }
  // Ordered, non-signalling compares: cmpltps, cmpleps, cmpgtps (as _CMP_GT_OS), cmpunordps.
  friend F8 lt(F8 a, F8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_LT_OS)}; }
  friend F8 le(F8 a, F8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_LE_OS)}; }
  friend F8 gt(F8 a, F8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_GT_OS)}; }
  friend F8 unordered(F8 a, F8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_UNORD_Q)}; }
  friend int movemask(F8 a) { return _mm256_movemask_ps(a.v); }
};

// gather4 for eight rays: two groups of four transposed, then joined.
RayLanes<F8> gather8(const Ray* rays, int n) {
  __m128 lo[8], hi[8];
  for (int l = 0; l < 8; ++l) {
    const float* f = &rays[l < n ? l : 0].origin.x;
    lo[l] = _mm_loadu_ps(f);
    hi[l] = _mm_loadu_ps(f + 2);
  }
  _MM_TRANSPOSE4_PS(lo[0], lo[1], lo[2], lo[3]);
  _MM_TRANSPOSE4_PS(lo[4], lo[5], lo[6], lo[7]);
  _MM_TRANSPOSE4_PS(hi[0], hi[1], hi[2], hi[3]);
  _MM_TRANSPOSE4_PS(hi[4], hi[5], hi[6], hi[7]);
  RayLanes<F8> r;
  for (int a = 0; a < 3; ++a) {
    r.o[a] = F8{_mm256_set_m128(lo[4 + a], lo[a])};
    r.d[a] = F8{_mm256_set_m128(hi[5 + a], hi[1 + a])};
    r.inv[a] = clamped_reciprocal(r.d[a]);
  }
  return r;
}

}  // namespace

void nearest8(const PacketObject* objects, std::size_t count, const Ray* rays, int n, float* t, std::int32_t* k) {
  F8 best_t, best_k;
  nearest(objects, count, gather8(rays, n), best_t, best_k);
  _mm256_storeu_ps(t, best_t.v);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(k), _mm256_castps_si256(best_k.v));
}

int occluded8(const PacketObject* objects, std::size_t count, const Ray* rays, const float* t_max, int n) {
  alignas(32) float limit[8];
  for (int l = 0; l < 8; ++l) limit[l] = t_max[l < n ? l : 0];
  return occluded(objects, count, gather8(rays, n), F8{_mm256_load_ps(limit)}, (1 << n) - 1);
}

}  // namespace rt::lanes
