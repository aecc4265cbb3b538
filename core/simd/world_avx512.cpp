// The triangle packets sixteen rays wide (AVX-512: what Embree's fastest
// mode runs on such a CPU). This file alone is compiled with -mavx512f
// -mavx512dq (and no FMA: -ffp-contract=off as all of rt_core), and World
// calls it only where lanes::avx512_available(). As in world_avx2.cpp, its
// lane type lives in an anonymous namespace, so every template instantiated
// here has internal linkage and no AVX-512 code can stand in for a function
// the other files share. The walks are triangle_packets.h's, so each lane
// gets exactly its single ray's answer, as at widths 4 and 8.

#include <immintrin.h>

#include <bit>
#include <optional>

#include "core/simd/lanes.h"
#include "core/simd/triangle_packets.h"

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

namespace {

// The normals of the lanes in `lanes` that hit object o (its scalars
// broadcast), by AnalyticObjects::make_hit's expressions in their order: local =
// to_local * (point - position) (glm's mat3 * vec3: (m[0][i] x + m[1][i] y)
// + m[2][i] z), the ellipsoid's local * inv_r * inv_r or the box's signed
// axis of the largest |local / size|, rotated back by transpose(to_local)
// (glm's dot(m[i], v), the same sum order) and, for the ellipsoid,
// normalized (v * (1 / sqrt(dot(v, v)))). A plane's is its world normal.
void object_normals(const PacketObject& o, const F16 point[3], __mmask16 lanes, F16 normal[3]) {
  auto blend = [lanes](F16 into, F16 v) { return F16{_mm512_mask_blend_ps(lanes, into.v, v.v)}; };
  if (o.shape == ShapeType::plane) {
    for (int a = 0; a < 3; ++a) normal[a] = blend(normal[a], F16::splat(o.size[a]));
    return;
  }
  F16 v[3], local[3], e[3], w[3];
  for (int a = 0; a < 3; ++a) v[a] = point[a] - F16::splat(o.position[a]);
  for (int i = 0; i < 3; ++i) {
    local[i] = (F16::splat(o.m[i]) * v[0] + F16::splat(o.m[3 + i]) * v[1]) + F16::splat(o.m[6 + i]) * v[2];
  }
  if (o.shape == ShapeType::ellipsoid) {
    for (int a = 0; a < 3; ++a) e[a] = (local[a] * F16::splat(o.size[a])) * F16::splat(o.size[a]);
  } else {
    // shapes::box_normal: x where |q.x| >= |q.y| and |q.x| >= |q.z|, else y
    // where |q.y| >= |q.z|, else z (NaNs compare false); copysign(1, q).
    F16 q[3], mag[3];
    const F16 sign = F16::splat(-0.0f);
    for (int a = 0; a < 3; ++a) {
      q[a] = local[a] / F16::splat(o.size[a]);
      mag[a] = andnot(sign, q[a]);
    }
    const __mmask16 x = _mm512_cmp_ps_mask(mag[0].v, mag[1].v, _CMP_GE_OQ) &
                        _mm512_cmp_ps_mask(mag[0].v, mag[2].v, _CMP_GE_OQ);
    const __mmask16 y = static_cast<__mmask16>(~x & _mm512_cmp_ps_mask(mag[1].v, mag[2].v, _CMP_GE_OQ));
    const __mmask16 z = static_cast<__mmask16>(~(x | y));
    const __mmask16 axis[3] = {x, y, z};
    for (int a = 0; a < 3; ++a) {
      const F16 unit = (q[a] & sign) | F16::splat(1.0f);
      e[a] = F16{_mm512_maskz_mov_ps(axis[a], unit.v)};
    }
  }
  for (int i = 0; i < 3; ++i) {
    w[i] = (F16::splat(o.m[3 * i]) * e[0] + F16::splat(o.m[3 * i + 1]) * e[1]) + F16::splat(o.m[3 * i + 2]) * e[2];
  }
  if (o.shape == ShapeType::ellipsoid) {
    const F16 inv = F16::splat(1.0f) / sqrt((w[0] * w[0] + w[1] * w[1]) + w[2] * w[2]);
    for (int a = 0; a < 3; ++a) w[a] = w[a] * inv;
  }
  for (int a = 0; a < 3; ++a) normal[a] = blend(normal[a], w[a]);
}

}  // namespace

void nearest16_hits(const PacketObject* objects, std::size_t count, const Ray* rays, int n,
                    std::optional<Hit>* out) {
  const RayLanes<F16> r = gather16(rays, n);
  F16 best_t, best_k;
  nearest(objects, count, r, best_t, best_k);
  const __m512i k = _mm512_castps_si512(best_k.v);
  const auto live = static_cast<__mmask16>((1u << n) - 1u);
  const __mmask16 hit = _mm512_mask_cmpge_epi32_mask(live, k, _mm512_setzero_si512());
  F16 point[3], normal[3];
  for (int a = 0; a < 3; ++a) {
    point[a] = r.o[a] + best_t * r.d[a];  // ray_at
    normal[a] = F16::zero();
  }
  alignas(64) std::int32_t ks[16];
  _mm512_store_si512(ks, k);
  // One pass per object that some lane hit.
  for (__mmask16 todo = hit; todo != 0;) {
    const std::int32_t o = ks[std::countr_zero(static_cast<unsigned>(todo))];
    const __mmask16 same = _mm512_mask_cmpeq_epi32_mask(todo, k, _mm512_set1_epi32(o));
    todo = static_cast<__mmask16>(todo & ~same);
    object_normals(objects[o], point, same, normal);
  }
  // Facing the ray: inside where dot(direction, n) > 0, and then flipped.
  const F16 facing = (r.d[0] * normal[0] + r.d[1] * normal[1]) + r.d[2] * normal[2];
  const __mmask16 inside = _mm512_cmp_ps_mask(facing.v, _mm512_setzero_ps(), _CMP_GT_OQ);
  alignas(64) float t[16], p[3][16], nv[3][16];
  _mm512_store_ps(t, best_t.v);
  for (int a = 0; a < 3; ++a) {
    _mm512_store_ps(p[a], point[a].v);
    _mm512_store_ps(nv[a], _mm512_mask_xor_ps(normal[a].v, inside, normal[a].v, _mm512_set1_ps(-0.0f)));
  }
  for (int l = 0; l < n; ++l) {
    if (((hit >> l) & 1) == 0) {
      out[l].reset();
      continue;
    }
    Hit& h = out[l].emplace();
    h.t = t[l];
    h.point = glm::vec3(p[0][l], p[1][l], p[2][l]);
    h.object = objects[ks[l]].index;
    h.primitive = 0;
    h.barycentric = glm::vec2(0.0f);
    h.inside = ((inside >> l) & 1) != 0;
    h.normal = glm::vec3(nv[0][l], nv[1][l], nv[2][l]);
    h.shading = h.normal;
  }
}

int occluded16(const PacketObject* objects, std::size_t count, const RayArrays& rays, const float* t_max, int n) {
  // Masked loads: nothing past n is read, and those lanes repeat ray 0.
  const auto live = static_cast<__mmask16>((1u << n) - 1u);
  auto lane16 = [live](const float* p) { return F16{_mm512_mask_loadu_ps(_mm512_set1_ps(p[0]), live, p)}; };
  RayLanes<F16> r;
  for (int a = 0; a < 3; ++a) {
    r.o[a] = lane16(rays.origin[a]);
    r.d[a] = lane16(rays.direction[a]);
    r.inv[a] = clamped_reciprocal(r.d[a]);
  }
  return occluded(objects, count, r, lane16(t_max), (1 << n) - 1);
}

}  // namespace rt::lanes
