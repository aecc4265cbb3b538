// The triangle packets sixteen rays wide (AVX-512: what Embree's fastest
// mode runs on such a CPU). This file alone is compiled with -mavx512f
// -mavx512dq (and no FMA: -ffp-contract=off as all of rt_core), and World
// calls it only where lanes::avx512_available(). As in world_avx2.cpp, its
// lane type lives in an anonymous namespace, so every template instantiated
// here has internal linkage and no AVX-512 code can stand in for a function
// the other files share. The walks are triangle_packets.h's, so each lane
// gets exactly its single ray's answer, as at widths 4 and 8.

#include <immintrin.h>

#include "core/lanes.h"
#include "core/triangle_packets.h"

namespace rt::lanes {
namespace {

// A mask is a lane vector of all-ones or all-zeros floats, as in F4 and F8
// (the compares' k-registers are widened to one: vpmovm2d), so the generic
// code's and / or / select and movemask (vpmovd2m: the sign bits) hold.
struct F16 {
  __m512 v;
  static constexpr int kWidth = 16;
  static F16 splat(float x) { return {_mm512_set1_ps(x)}; }
  static F16 zero() { return {_mm512_setzero_ps()}; }
  static F16 all_ones() { return {_mm512_castsi512_ps(_mm512_set1_epi32(-1))}; }
  static F16 index(std::int32_t k) { return {_mm512_castsi512_ps(_mm512_set1_epi32(k))}; }
  static F16 from_kmask(__mmask16 k) { return {_mm512_castsi512_ps(_mm512_movm_epi32(k))}; }
  friend F16 operator+(F16 a, F16 b) { return {_mm512_add_ps(a.v, b.v)}; }
  friend F16 operator-(F16 a, F16 b) { return {_mm512_sub_ps(a.v, b.v)}; }
  friend F16 operator*(F16 a, F16 b) { return {_mm512_mul_ps(a.v, b.v)}; }
  friend F16 operator/(F16 a, F16 b) { return {_mm512_div_ps(a.v, b.v)}; }
  friend F16 operator&(F16 a, F16 b) { return {_mm512_and_ps(a.v, b.v)}; }
  friend F16 operator|(F16 a, F16 b) { return {_mm512_or_ps(a.v, b.v)}; }
  friend F16 operator^(F16 a, F16 b) { return {_mm512_xor_ps(a.v, b.v)}; }
  friend F16 andnot(F16 a, F16 b) { return {_mm512_andnot_ps(a.v, b.v)}; }
  // vminps / vmaxps: the second operand when either is NaN, as minps /
  // maxps. (min, max and sqrt: the zero-masking forms with every lane set: the same
  // instruction, without GCC 12's false -Wmaybe-uninitialized on the
  // unmasked intrinsics' undefined pass-through operand.)
  friend F16 min(F16 a, F16 b) { return {_mm512_maskz_min_ps(0xffff, a.v, b.v)}; }
  friend F16 max(F16 a, F16 b) { return {_mm512_maskz_max_ps(0xffff, a.v, b.v)}; }
  friend F16 sqrt(F16 a) { return {_mm512_maskz_sqrt_ps(0xffff, a.v)}; }
  // The predicates of F8's compares.
  friend F16 lt(F16 a, F16 b) { return from_kmask(_mm512_cmp_ps_mask(a.v, b.v, _CMP_LT_OS)); }
  friend F16 eq(F16 a, F16 b) { return from_kmask(_mm512_cmp_ps_mask(a.v, b.v, _CMP_EQ_OQ)); }
  friend F16 le(F16 a, F16 b) { return from_kmask(_mm512_cmp_ps_mask(a.v, b.v, _CMP_LE_OS)); }
  friend F16 gt(F16 a, F16 b) { return from_kmask(_mm512_cmp_ps_mask(a.v, b.v, _CMP_GT_OS)); }
  friend F16 unordered(F16 a, F16 b) { return from_kmask(_mm512_cmp_ps_mask(a.v, b.v, _CMP_UNORD_Q)); }
  friend int movemask(F16 a) { return static_cast<int>(_mm512_movepi32_mask(_mm512_castps_si512(a.v))); }
  friend void store(float* p, F16 a) { _mm512_storeu_ps(p, a.v); }
  static F16 from_mask(int m) { return from_kmask(static_cast<__mmask16>(m)); }
};

}  // namespace

// select at 16 lanes: one blend on the mask's sign bits (vpmovd2m,
// vblendmps) instead of and / andnot / or; the same lanes as the generic
// form, since a mask lane is all ones or all zeros. (Internal linkage: F16
// is in the anonymous namespace.)
template <>
inline F16 select<F16>(F16 mask, F16 a, F16 b) {
  return {_mm512_mask_blend_ps(_mm512_movepi32_mask(_mm512_castps_si512(mask.v)), b.v, a.v)};
}

namespace {

// Four SSE registers (lanes 0-3, 4-7, ...) as one.
__m512 join(__m128 a, __m128 b, __m128 c, __m128 d) {
  __m512 v = _mm512_castps128_ps512(a);
  v = _mm512_insertf32x4(v, b, 1);
  v = _mm512_insertf32x4(v, c, 2);
  return _mm512_insertf32x4(v, d, 3);
}

// gather4 for sixteen rays: four groups of four transposed, then joined
// (lanes past n repeat ray 0; their answers are dropped).
RayLanes<F16> gather16(const Ray* rays, int n) {
  __m128 lo[16], hi[16];
  for (int l = 0; l < 16; ++l) {
    const float* f = &rays[l < n ? l : 0].origin.x;
    lo[l] = _mm_loadu_ps(f);
    hi[l] = _mm_loadu_ps(f + 2);
  }
  for (int g = 0; g < 16; g += 4) {
    _MM_TRANSPOSE4_PS(lo[g], lo[g + 1], lo[g + 2], lo[g + 3]);
    _MM_TRANSPOSE4_PS(hi[g], hi[g + 1], hi[g + 2], hi[g + 3]);
  }
  RayLanes<F16> r;
  for (int a = 0; a < 3; ++a) {
    r.o[a] = F16{join(lo[a], lo[4 + a], lo[8 + a], lo[12 + a])};
    r.d[a] = F16{join(hi[1 + a], hi[5 + a], hi[9 + a], hi[13 + a])};
    r.inv[a] = clamped_reciprocal(r.d[a]);
  }
  return r;
}

F16 lanes_below(int n) { return F16::from_mask((1 << n) - 1); }

// The shadow rays' lengths t_max[0..n) in lanes (lanes past n repeat ray 0's).
F16 limits16(const float* t_max, int n) {
  alignas(64) float limit[16];
  for (int l = 0; l < 16; ++l) limit[l] = t_max[l < n ? l : 0];
  return F16{_mm512_load_ps(limit)};
}

}  // namespace

void triangles_nearest16(const TriangleView& w, const Ray* rays, int n, float* t, std::int32_t* object,
                         std::int32_t* primitive, std::int32_t* instance, std::int32_t* record) {
  auto load = [](const std::int32_t* p) { return F16{_mm512_castsi512_ps(_mm512_loadu_si512(p))}; };
  auto save = [](std::int32_t* p, F16 v) { _mm512_storeu_si512(p, _mm512_castps_si512(v.v)); };
  tri::PacketBest<F16> best{F16{_mm512_loadu_ps(t)}, load(object), load(primitive), load(instance), load(record)};
  tri::nearest_packet(w, gather16(rays, n), lanes_below(n), best);
  _mm512_storeu_ps(t, best.t.v);
  save(object, best.object);
  save(primitive, best.primitive);
  save(instance, best.instance);
  save(record, best.record);
}

int triangles_occluded16(const TriangleView& w, const Ray* rays, const float* t_max, int n, int blocked) {
  return tri::occluded_packet(w, gather16(rays, n), limits16(t_max, n), (1 << n) - 1, blocked);
}

// The small scenes' packet test (lanes.h's nearest / occluded, the shape
// tests every width shares) sixteen rays at a time: lanes::nearest8's and
// occluded8's answers for n <= 16 rays.
void nearest16(const PacketObject* objects, std::size_t count, const Ray* rays, int n, float* t, std::int32_t* k) {
  F16 best_t, best_k;
  nearest(objects, count, gather16(rays, n), best_t, best_k);
  _mm512_storeu_ps(t, best_t.v);
  _mm512_storeu_si512(k, _mm512_castps_si512(best_k.v));
}

int occluded16(const PacketObject* objects, std::size_t count, const Ray* rays, const float* t_max, int n) {
  return occluded(objects, count, gather16(rays, n), limits16(t_max, n), (1 << n) - 1);
}

}  // namespace rt::lanes
