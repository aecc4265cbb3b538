// The packet path eight rays wide. This file alone is compiled with -mavx2
// (and no FMA: -ffp-contract=off as all of rt_core), and World calls it only
// where lanes::avx2_available(). Its lane type lives in an anonymous
// namespace, so every template instantiated here has internal linkage and
// no AVX code can stand in for a function the SSE files share.

#include <immintrin.h>

#include <cstring>
#include <limits>

#include "core/simd/lanes.h"
#include "core/simd/triangle_packets.h"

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
  friend F8 eq(F8 a, F8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_EQ_OQ)}; }
  friend F8 le(F8 a, F8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_LE_OS)}; }
  friend F8 gt(F8 a, F8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_GT_OS)}; }
  friend F8 unordered(F8 a, F8 b) { return {_mm256_cmp_ps(a.v, b.v, _CMP_UNORD_Q)}; }
  friend int movemask(F8 a) { return _mm256_movemask_ps(a.v); }
  friend void store(float* p, F8 a) { _mm256_storeu_ps(p, a.v); }
  static F8 from_mask(int m) {
    const __m256i bit = _mm256_setr_epi32(1, 2, 4, 8, 16, 32, 64, 128);
    return {_mm256_castsi256_ps(_mm256_cmpeq_epi32(_mm256_and_si256(_mm256_set1_epi32(m), bit), bit))};
  }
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

// The lanes below n.
F8 lanes_below(int n) {
  return F8{_mm256_castsi256_ps(
      _mm256_cmpgt_epi32(_mm256_set1_epi32(n), _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7)))};
}

ShapeRef record_ref(const float* record) {
  std::uint32_t tag;
  std::memcpy(&tag, record + 15, sizeof tag);
  return {record, record + 9, record + 12, static_cast<ShapeType>(tag >> kRecordShapeShift)};
}
std::int32_t record_index(const float* record) {
  std::uint32_t tag;
  std::memcpy(&tag, record + 15, sizeof tag);
  return static_cast<std::int32_t>(tag & ((1u << kRecordShapeShift) - 1));
}

// World::intersect's best hit per lane: (t, scene index), replaced when a
// t is smaller or equal with a lower index.
struct Best {
  F8 t = F8::splat(std::numeric_limits<float>::infinity());
  __m256i index = _mm256_setzero_si256();
  __m256i code = _mm256_set1_epi32(-1);

  void accept(F8 t_new, std::int32_t scene_index, std::int32_t code_new, F8 active) {
    const __m256i idx = _mm256_set1_epi32(scene_index);
    const F8 lower{_mm256_castsi256_ps(_mm256_cmpgt_epi32(index, idx))};
    const F8 closer = (lt(t_new, t) | (eq(t_new, t) & lower)) & active;
    t = select(closer, t_new, t);
    const __m256i m = _mm256_castps_si256(closer.v);
    index = _mm256_blendv_epi8(index, idx, m);
    code = _mm256_blendv_epi8(code, _mm256_set1_epi32(code_new), m);
  }
};

// What the slab tests of the tree walks read of the rays.
traverse::BoxLanes<F8> box_lanes(const RayLanes<F8>& r) {
  traverse::BoxLanes<F8> b;
  for (int a = 0; a < 3; ++a) {
    b.o[a] = r.o[a];
    b.inv[a] = r.inv[a];
  }
  return b;
}

constexpr std::int32_t kKindBlock = 1 << kKindShift;
constexpr std::int32_t kKindPlane = 2 << kKindShift;

// fn(record, what a hit on it is reported as) for every object of a leaf.
template <class Fn>
void for_each_record(const TreeView& w, std::uint32_t code, Fn&& fn) {
  const std::uint32_t first = code & kFirstMask, count = (code & ~kLeafBit) >> kCountShift;
  if (count == 0) fn(w.singles + static_cast<std::size_t>(first) * kRecordFloats, static_cast<std::int32_t>(first));
  for (std::uint32_t b = first; b < first + count; ++b) {
    for (std::uint32_t l = 0; l < w.block_used[b]; ++l) {
      const std::uint32_t slot = b * 4 + l;
      fn(w.block_records + static_cast<std::size_t>(slot) * kRecordFloats, kKindBlock | static_cast<std::int32_t>(slot));
    }
  }
}

}  // namespace

// One traversal for up to eight rays. Every lane sees what its own ray
// would see in World::intersect: the planes first, then a child only where
// the lane meets the child's box within (0, its best t), a popped subtree
// only while its entry distance is within the lane's best t, and each
// object through the same shape test, accepted by the same rule (smaller t,
// or equal t and lower index). Only the order of visits is shared, and the
// rule makes the answer independent of it.
void tree_nearest8(const TreeView& w, const Ray* rays, int n, float* t, std::int32_t* k) {
  const RayLanes<F8> r = gather8(rays, n);
  const F8 zero = F8::zero(), inf = F8::splat(std::numeric_limits<float>::infinity());
  const F8 valid = lanes_below(n);
  Best best;
  for (std::size_t p = 0; p < w.plane_count; ++p) {
    best.accept(plane_t(ref(w.planes[p]), r, zero, inf), static_cast<std::int32_t>(w.plane_index[p]),
                kKindPlane | static_cast<std::int32_t>(p), valid);
  }
  if (w.nodes != nullptr) {
    // The triangle BVHs' packet walk with the exact slab test (Slack = false).
    traverse::nearest_n<false>(w.nodes, box_lanes(r), valid, best.t, [&](std::uint32_t code, F8 active) {
      for_each_record(w, code, [&](const float* rec, std::int32_t hit_code) {
        best.accept(object_t(record_ref(rec), r, zero, inf), record_index(rec), hit_code, active);
      });
    });
  }
  _mm256_storeu_ps(t, best.t.v);
  _mm256_storeu_si256(reinterpret_cast<__m256i*>(k), best.code);
}

// World::occluded for up to eight rays: a lane is blocked by what blocks
// its own ray there (planes, then objects in the boxes it meets within
// (0, t_max)); blocked lanes leave the traversal.
int tree_occluded8(const TreeView& w, const Ray* rays, const float* t_max, int n) {
  const RayLanes<F8> r = gather8(rays, n);
  alignas(32) float limit[8];
  for (int l = 0; l < 8; ++l) limit[l] = t_max[l < n ? l : 0];
  const F8 zero = F8::zero(), t_max8{_mm256_load_ps(limit)};
  const int lanes = (1 << n) - 1;
  int blocked = 0;
  for (std::size_t p = 0; p < w.plane_count; ++p) {
    blocked |= movemask(lt(plane_t(ref(w.planes[p]), r, zero, t_max8), t_max8));
    if ((blocked & lanes) == lanes) return lanes;
  }
  if (w.nodes == nullptr) return blocked & lanes;
  traverse::any_n<false>(w.nodes, box_lanes(r), lanes_below(n), t_max8, lanes, blocked,
                         [&](std::uint32_t code, F8 active) {
                           for_each_record(w, code, [&](const float* rec, std::int32_t) {
                             blocked |= movemask(lt(object_t(record_ref(rec), r, zero, t_max8), t_max8) & active);
                           });
                         });
  return blocked & lanes;
}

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

int occluded8(const PacketObject* objects, std::size_t count, const RayArrays& rays, const float* t_max, int n) {
  auto lane8 = [n](const float* p) {
    if (n == 8) return F8{_mm256_loadu_ps(p)};
    alignas(32) float v[8];
    for (int l = 0; l < 8; ++l) v[l] = p[l < n ? l : 0];
    return F8{_mm256_load_ps(v)};
  };
  RayLanes<F8> r;
  for (int a = 0; a < 3; ++a) {
    r.o[a] = lane8(rays.origin[a]);
    r.d[a] = lane8(rays.direction[a]);
    r.inv[a] = clamped_reciprocal(r.d[a]);
  }
  return occluded(objects, count, r, lane8(t_max), (1 << n) - 1);
}

void triangles_nearest8(const TriangleView& w, const Ray* rays, int n, float* t, std::int32_t* object,
                        std::int32_t* primitive, std::int32_t* instance, std::int32_t* record) {
  auto load = [](const std::int32_t* p) { return F8{_mm256_castsi256_ps(_mm256_loadu_si256(reinterpret_cast<const __m256i*>(p)))}; };
  auto save = [](std::int32_t* p, F8 v) { _mm256_storeu_si256(reinterpret_cast<__m256i*>(p), _mm256_castps_si256(v.v)); };
  tri::PacketBest<F8> best{F8{_mm256_loadu_ps(t)}, load(object), load(primitive), load(instance), load(record)};
  tri::nearest_packet(w, gather8(rays, n), lanes_below(n), best);
  _mm256_storeu_ps(t, best.t.v);
  save(object, best.object);
  save(primitive, best.primitive);
  save(instance, best.instance);
  save(record, best.record);
}

int triangles_occluded8(const TriangleView& w, const Ray* rays, const float* t_max, int n, int blocked) {
  alignas(32) float limit[8];
  for (int l = 0; l < 8; ++l) limit[l] = t_max[l < n ? l : 0];
  return tri::occluded_packet(w, gather8(rays, n), F8{_mm256_load_ps(limit)}, (1 << n) - 1, blocked);
}

}  // namespace rt::lanes
