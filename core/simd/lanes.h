#pragma once
// The ray tests written once for any lane width: V is a lane type (F1 and
// F4 here, scalar and SSE; F8 in world_avx2.cpp, AVX2) with IEEE
// single-precision lane arithmetic. Each lane performs exactly the scalar
// tests' operations of core/geometry/shapes.h in their order, so every width gives
// the same bits.
// No FMA: rt_core is built with -ffp-contract=off and these are plain
// multiplies and adds.

#include <immintrin.h>

#include <bit>
#include <cstddef>
#include <cstdint>
#include <optional>

#include "core/accel/bvh.h"
#include "core/geometry/hit.h"
#include "core/geometry/ray.h"
#include "core/accel/ray_arrays.h"
#include "core/scene/scene.h"
#include "core/accel/slab.h"

namespace rt::lanes {

// One object of a small scene as the packet tests read it, every value a
// scalar that a test broadcasts to all lanes. 92 bytes.
struct PacketObject {
  float m[9];         // world -> object rotation, m[c * 3 + r] = to_local[c][r]
  float position[3];  // world position (planes: a point on them)
  float size[3];      // plane: world unit normal; ellipsoid: 1 / radii; box: half sizes
  float lo[3], hi[3]; // the padded world box (bounded shapes only)
  std::uint32_t index = 0;  // the object's index in Scene::objects
  ShapeType shape = ShapeType::ellipsoid;
};

// Where a test reads an object's numbers: a PacketObject's, or the same
// fields of AnalyticObjects' per-object record (to_local, position, size in a row).
struct ShapeRef {
  const float* m;         // 9 floats, m[c * 3 + r] = to_local[c][r]
  const float* position;  // 3 floats
  const float* size;      // 3 floats
  ShapeType shape;
};

// Always inlined: world_avx2.cpp includes this header too, and no
// out-of-line copy built with AVX may stand in for the SSE files' one.
[[gnu::always_inline]] inline ShapeRef ref(const PacketObject& o) { return {o.m, o.position, o.size, o.shape}; }

// SSE lanes.
struct F4 {
  __m128 v;
  static constexpr int kWidth = 4;
  static F4 splat(float x) { return {_mm_set1_ps(x)}; }
  static F4 zero() { return {_mm_setzero_ps()}; }
  static F4 all_ones() { return {_mm_castsi128_ps(_mm_set1_epi32(-1))}; }
  static F4 index(std::int32_t k) { return {_mm_castsi128_ps(_mm_set1_epi32(k))}; }
  friend F4 operator+(F4 a, F4 b) { return {_mm_add_ps(a.v, b.v)}; }
  friend F4 operator-(F4 a, F4 b) { return {_mm_sub_ps(a.v, b.v)}; }
  friend F4 operator*(F4 a, F4 b) { return {_mm_mul_ps(a.v, b.v)}; }
  friend F4 operator/(F4 a, F4 b) { return {_mm_div_ps(a.v, b.v)}; }
  friend F4 operator&(F4 a, F4 b) { return {_mm_and_ps(a.v, b.v)}; }
  friend F4 operator|(F4 a, F4 b) { return {_mm_or_ps(a.v, b.v)}; }
  friend F4 operator^(F4 a, F4 b) { return {_mm_xor_ps(a.v, b.v)}; }
  friend F4 andnot(F4 a, F4 b) { return {_mm_andnot_ps(a.v, b.v)}; }  // ~a & b
  // minps / maxps: the second operand when either is NaN.
  friend F4 min(F4 a, F4 b) { return {_mm_min_ps(a.v, b.v)}; }
  friend F4 max(F4 a, F4 b) { return {_mm_max_ps(a.v, b.v)}; }
  friend F4 sqrt(F4 a) { return {_mm_sqrt_ps(a.v)}; }
  friend F4 lt(F4 a, F4 b) { return {_mm_cmplt_ps(a.v, b.v)}; }
  friend F4 eq(F4 a, F4 b) { return {_mm_cmpeq_ps(a.v, b.v)}; }
  friend F4 le(F4 a, F4 b) { return {_mm_cmple_ps(a.v, b.v)}; }
  friend F4 gt(F4 a, F4 b) { return {_mm_cmpgt_ps(a.v, b.v)}; }
  friend F4 unordered(F4 a, F4 b) { return {_mm_cmpunord_ps(a.v, b.v)}; }
  friend int movemask(F4 a) { return _mm_movemask_ps(a.v); }
  friend void store(float* p, F4 a) { _mm_storeu_ps(p, a.v); }
  // Lane l all ones where bit l of m is set.
  static F4 from_mask(int m) {
    const __m128i bit = _mm_setr_epi32(1, 2, 4, 8);
    return {_mm_castsi128_ps(_mm_cmpeq_epi32(_mm_and_si128(_mm_set1_epi32(m), bit), bit))};
  }
};

// One lane: the templates below at width 1, a scalar float. A mask is a
// float whose bits are all ones or all zeros, as in the vector types, and
// each operation is its SSE instruction's scalar form (min / max: the
// second operand when either is NaN; sqrtss), so a width-1 lane gets the
// bits of any lane of F4 or F8 (tests/core/simd/shape_lanes_test.cpp).
struct F1 {
  float v;
  static constexpr int kWidth = 1;
  static F1 splat(float x) { return {x}; }
  static F1 zero() { return {0.0f}; }
  static F1 all_ones() { return bits(~0u); }
  static F1 index(std::int32_t k) { return bits(static_cast<std::uint32_t>(k)); }
  static F1 bits(std::uint32_t u) { return {std::bit_cast<float>(u)}; }
  static F1 mask(bool b) { return bits(b ? ~0u : 0u); }
  [[nodiscard]] std::uint32_t u() const { return std::bit_cast<std::uint32_t>(v); }
  friend F1 operator+(F1 a, F1 b) { return {a.v + b.v}; }
  friend F1 operator-(F1 a, F1 b) { return {a.v - b.v}; }
  friend F1 operator*(F1 a, F1 b) { return {a.v * b.v}; }
  friend F1 operator/(F1 a, F1 b) { return {a.v / b.v}; }
  friend F1 operator&(F1 a, F1 b) { return bits(a.u() & b.u()); }
  friend F1 operator|(F1 a, F1 b) { return bits(a.u() | b.u()); }
  friend F1 operator^(F1 a, F1 b) { return bits(a.u() ^ b.u()); }
  friend F1 andnot(F1 a, F1 b) { return bits(~a.u() & b.u()); }
  friend F1 min(F1 a, F1 b) { return {a.v < b.v ? a.v : b.v}; }
  friend F1 max(F1 a, F1 b) { return {a.v > b.v ? a.v : b.v}; }
  friend F1 sqrt(F1 a) { return {_mm_cvtss_f32(_mm_sqrt_ss(_mm_set_ss(a.v)))}; }
  friend F1 lt(F1 a, F1 b) { return mask(a.v < b.v); }
  friend F1 eq(F1 a, F1 b) { return mask(a.v == b.v); }
  friend F1 le(F1 a, F1 b) { return mask(a.v <= b.v); }
  friend F1 gt(F1 a, F1 b) { return mask(a.v > b.v); }
  friend F1 unordered(F1 a, F1 b) { return mask(a.v != a.v || b.v != b.v); }  // NOLINT(misc-redundant-expression)
  friend int movemask(F1 a) { return static_cast<int>(a.u() >> 31); }
  friend void store(float* p, F1 a) { *p = a.v; }
  static F1 from_mask(int m) { return mask((m & 1) != 0); }
};

template <class V>
struct RayLanes {
  V o[3], d[3];
  V inv[3];  // 1 / d clamped to +-1e30 with d's sign, as the tree's slab test has it
};

template <class V>
inline V select(V mask, V a, V b) {
  return (mask & a) | andnot(mask, b);
}

template <class V>
inline V negate(V a) {
  return a ^ V::splat(-0.0f);
}

template <class V>
inline V surrounds(V t, V t_min, V t_max) {
  return lt(t_min, t) & lt(t, t_max);
}

// 1 / d clamped to +-1e30 keeping the sign (a zero component's inf too).
template <class V>
inline V clamped_reciprocal(V d) {
  const V inv = V::splat(1.0f) / d;
  const V sign = inv & V::splat(-0.0f);
  return min(andnot(V::splat(-0.0f), inv), V::splat(1e30f)) | sign;
}

// The lanes (all bits set) whose ray meets the object's padded box within
// [t_min, t_max]: the tree's slab test (core/accel/slab.h, exact form).
template <class V>
inline V box_mask(const PacketObject& b, const RayLanes<V>& r, V t_min, V t_max) {
  V t_near;
  return slab_lanes<false>(b.lo, b.hi, r.o, r.inv, t_min, t_max, t_near);
}

// Where a shape test reads an object's numbers, as lanes; two kinds, so
// each test below is written once for both:
// - Broadcast: one object in every lane (a packet of rays, a ray a lane),
// - BlockLanes: one object a lane (Block4: up to four objects of one shape,
//   SoA, against one ray broadcast to every lane; the object tree's leaves).
template <class V>
struct Broadcast {
  ShapeRef s;
  [[gnu::always_inline]] V m(int i) const { return V::splat(s.m[i]); }
  [[gnu::always_inline]] V position(int a) const { return V::splat(s.position[a]); }
  [[gnu::always_inline]] V size(int a) const { return V::splat(s.size[a]); }
};

// Up to four bounded objects of one shape, one a lane. m[c * 3 + r] holds
// to_local[c][r]; an unused lane has NaN in position, which misses every ray.
struct Block4 {
  __m128 m[9];         // world -> object rotation
  __m128 position[3];
  __m128 size[3];      // ellipsoid: 1 / radii; box: half sizes
};
struct BlockLanes {
  const Block4& b;
  [[gnu::always_inline]] F4 m(int i) const { return F4{b.m[i]}; }
  [[gnu::always_inline]] F4 position(int a) const { return F4{b.position[a]}; }
  [[gnu::always_inline]] F4 size(int a) const { return F4{b.size[a]}; }
};

// Row r of glm's mat3 * vec3: m[0][r] x + m[1][r] y + m[2][r] z, in that order.
template <class V, class S>
[[gnu::always_inline]] inline V mat_row(const S& s, int r, V x, V y, V z) {
  return (s.m(r) * x + s.m(3 + r) * y) + s.m(6 + r) * z;
}

// The shape tests of rays o + t d (o, d: x, y, z lanes) against the
// object(s) of S. Each lane performs the operations of core/geometry/shapes.h's
// scalar tests in their order (glm's mat3 * vec3 is mat_row, its dot is
// (x + y) + z), and lane arithmetic is IEEE single precision like the scalar
// code, so every width and both sources give the same bits; the scalar
// early returns become masks.

// shapes::intersect_plane of AnalyticObjects::plane_t: -dot(n, o - p) / dot(n, d),
// the normal in world space (size).
template <class V, class S>
[[gnu::always_inline]] inline V plane_lanes(const S& p, const V* o, const V* d, V t_min, V t_max) {
  const V wx = o[0] - p.position(0), wy = o[1] - p.position(1), wz = o[2] - p.position(2);
  const V nx = p.size(0), ny = p.size(1), nz = p.size(2);
  const V n_o = (nx * wx + ny * wy) + nz * wz;
  const V n_d = (nx * d[0] + ny * d[1]) + nz * d[2];
  const V t = negate(n_o) / n_d;
  return select(surrounds(t, t_min, t_max), t, V::splat(__builtin_inff()));
}

// shapes::intersect_ellipsoid after the rotation into object space; a
// negative (or NaN) discriminant makes every root NaN, which no interval
// surrounds: the scalar early return as a mask.
template <class V, class S>
[[gnu::always_inline]] inline V ellipsoid_lanes(const S& e, const V* o, const V* d, V t_min, V t_max) {
  const V wx = o[0] - e.position(0), wy = o[1] - e.position(1), wz = o[2] - e.position(2);
  const V sx = e.size(0), sy = e.size(1), sz = e.size(2);
  const V osx = mat_row(e, 0, wx, wy, wz) * sx;
  const V osy = mat_row(e, 1, wx, wy, wz) * sy;
  const V osz = mat_row(e, 2, wx, wy, wz) * sz;
  const V dsx = mat_row(e, 0, d[0], d[1], d[2]) * sx;
  const V dsy = mat_row(e, 1, d[0], d[1], d[2]) * sy;
  const V dsz = mat_row(e, 2, d[0], d[1], d[2]) * sz;
  const V a = (dsx * dsx + dsy * dsy) + dsz * dsz;
  const V b = (osx * dsx + osy * dsy) + osz * dsz;
  const V c = ((osx * osx + osy * osy) + osz * osz) - V::splat(1.0f);
  const V disc = b * b - a * c;
  const V miss = V::splat(__builtin_inff());
  if constexpr (V::kWidth == 1) {
    // The scalar early return, kept at width 1 where a branch costs less
    // than the square root and two divisions (the same answer either way).
    if (!(disc.v >= 0.0f)) return miss;
  }
  const V s = sqrt(disc);
  const V nb = negate(b);
  const V t1 = (nb - s) / a;
  const V t2 = (nb + s) / a;
  return select(surrounds(t1, t_min, t_max), t1, select(surrounds(t2, t_min, t_max), t2, miss));
}

// std::fmax / std::fmin: a NaN operand yields the other one. maxps returns
// its second operand when either is NaN, so only a NaN b needs fixing.
template <class V>
inline V fmax(V a, V b) {
  return select(unordered(b, b), a, max(a, b));
}
template <class V>
inline V fmin(V a, V b) {
  return select(unordered(b, b), a, min(a, b));
}

// shapes::intersect_box after the rotation into object space.
template <class V, class S>
[[gnu::always_inline]] inline V box_lanes(const S& b, const V* o, const V* d, V t_min, V t_max) {
  const V wx = o[0] - b.position(0), wy = o[1] - b.position(1), wz = o[2] - b.position(2);
  V lo[3], hi[3];
  for (int k = 0; k < 3; ++k) {
    const V ok = mat_row(b, k, wx, wy, wz);
    const V inv_d = V::splat(1.0f) / mat_row(b, k, d[0], d[1], d[2]);
    const V s = b.size(k);
    const V t1 = (negate(s) - ok) * inv_d;
    const V t2 = (s - ok) * inv_d;
    lo[k] = min(t2, t1);  // glm::min(t1, t2) = t2 < t1 ? t2 : t1
    hi[k] = max(t2, t1);  // glm::max(t1, t2) = t1 < t2 ? t2 : t1
  }
  const V t_near = fmax(fmax(lo[0], lo[1]), lo[2]);
  const V t_far = fmin(fmin(hi[0], hi[1]), hi[2]);
  const V miss = V::splat(__builtin_inff());
  const V t = select(surrounds(t_near, t_min, t_max), t_near, select(surrounds(t_far, t_min, t_max), t_far, miss));
  return select(gt(t_near, t_far), miss, t);
}

// One object against a packet of rays (a ray a lane).
template <class V>
inline V plane_t(const ShapeRef& p, const RayLanes<V>& r, V t_min, V t_max) {
  return plane_lanes(Broadcast<V>{p}, r.o, r.d, t_min, t_max);
}
template <class V>
inline V ellipsoid_t(const ShapeRef& e, const RayLanes<V>& r, V t_min, V t_max) {
  return ellipsoid_lanes(Broadcast<V>{e}, r.o, r.d, t_min, t_max);
}
template <class V>
inline V box_t(const ShapeRef& b, const RayLanes<V>& r, V t_min, V t_max) {
  return box_lanes(Broadcast<V>{b}, r.o, r.d, t_min, t_max);
}

template <class V>
inline V object_t(const ShapeRef& o, const RayLanes<V>& r, V t_min, V t_max) {
  switch (o.shape) {
    case ShapeType::plane: return plane_t(o, r, t_min, t_max);
    case ShapeType::ellipsoid: return ellipsoid_t(o, r, t_min, t_max);
    case ShapeType::box:
    case ShapeType::triangle:  // never a PacketObject (core/accel/triangle_instances.h)
    case ShapeType::mesh: break;
  }
  return box_t(o, r, t_min, t_max);
}

// Nearest hits of V::kWidth rays: every object in scene order with a strict
// `<`, so the nearest t wins and an equal t keeps the lower index, as the
// tree's traversal decides. Each shape returns its nearest root inside
// (0, inf), which is below the best so far exactly when the traversal's
// narrower range would have let it through; a bounded object counts only in
// the lanes that meet its box, as only those reach it through the tree.
// t[l] is +inf and k[l] is -1 where lane l hits nothing.
template <class V>
inline void nearest(const PacketObject* objects, std::size_t count, const RayLanes<V>& r, V& best_t, V& best_k) {
  const V t_min = V::zero(), t_max = V::splat(__builtin_inff());
  best_t = t_max;
  best_k = V::all_ones();
  for (std::size_t k = 0; k < count; ++k) {
    const PacketObject& o = objects[k];
    V live = V::all_ones();
    if (o.shape != ShapeType::plane) {
      live = box_mask(o, r, t_min, best_t);
      if (movemask(live) == 0) continue;
    }
    const V t = object_t(ref(o), r, t_min, t_max);
    const V closer = lt(t, best_t) & live;
    best_t = select(closer, t, best_t);
    best_k = select(closer, V::index(static_cast<std::int32_t>(k)), best_k);
  }
}

// The mask of the lanes in `lanes` whose shadow ray meets an object with
// 0 < t < t_max; stops once all of them are blocked.
template <class V>
inline int occluded(const PacketObject* objects, std::size_t count, const RayLanes<V>& r, V t_max, int lanes) {
  const V t_min = V::zero();
  int mask = 0;
  for (std::size_t k = 0; k < count; ++k) {
    const PacketObject& o = objects[k];
    V live = V::all_ones();
    if (o.shape != ShapeType::plane) {
      live = box_mask(o, r, t_min, t_max);
      if ((movemask(live) & ~mask & lanes) == 0) continue;
    }
    mask |= movemask(lt(object_t(ref(o), r, t_min, t_max), t_max) & live);
    if ((mask & lanes) == lanes) break;
  }
  return mask & lanes;
}

// Up to four rays in SSE lanes; lanes from n on repeat ray 0 (their answers
// are dropped). Two 16-byte loads a ray, both inside its 24 bytes (origin
// and direction.x; origin.z and direction), and two 4x4 transposes.
inline RayLanes<F4> gather4(const Ray* rays, int n) {
  static_assert(sizeof(Ray) == 24 && offsetof(Ray, direction) == 12);
  __m128 lo[4], hi[4];
  for (int l = 0; l < 4; ++l) {
    const float* f = &rays[l < n ? l : 0].origin.x;
    lo[l] = _mm_loadu_ps(f);
    hi[l] = _mm_loadu_ps(f + 2);
  }
  _MM_TRANSPOSE4_PS(lo[0], lo[1], lo[2], lo[3]);  // rows: origin x, y, z, direction x
  _MM_TRANSPOSE4_PS(hi[0], hi[1], hi[2], hi[3]);  // rows: origin z, direction x, y, z
  RayLanes<F4> r;
  for (int a = 0; a < 3; ++a) {
    r.o[a] = F4{lo[a]};
    r.d[a] = F4{hi[a + 1]};
    r.inv[a] = clamped_reciprocal(r.d[a]);
  }
  return r;
}

// Up to four rays of arrays in SSE lanes, as gather4 (lanes from n on
// repeat ray 0).
inline RayLanes<F4> load4(const RayArrays& rays, int n) {
  auto lane4 = [n](const float* p) {
    return n == 4 ? F4{_mm_loadu_ps(p)} : F4{_mm_setr_ps(p[0], p[n > 1 ? 1 : 0], p[n > 2 ? 2 : 0], p[0])};
  };
  RayLanes<F4> r;
  for (int a = 0; a < 3; ++a) {
    r.o[a] = lane4(rays.origin[a]);
    r.d[a] = lane4(rays.direction[a]);
    r.inv[a] = clamped_reciprocal(r.d[a]);
  }
  return r;
}

// What the tree's packet traversal reads of a World, as plain arrays.
// Records are AnalyticObjects::Prim: 16 floats, to_local (9), position (3), size (3)
// and the tag (a uint32: scene index | shape << kRecordShapeShift).
struct TreeView {
  const Bvh4Node* nodes = nullptr;
  const float* singles = nullptr;            // one-object leaves' records
  const float* block_records = nullptr;      // block b's lane l at record b * 4 + l
  const std::uint8_t* block_used = nullptr;  // lanes in use per block
  const PacketObject* planes = nullptr;      // tested before the tree, in scene order
  const std::uint32_t* plane_index = nullptr;
  std::size_t plane_count = 0;
};
inline constexpr int kRecordFloats = 16;
inline constexpr int kRecordShapeShift = 30;
// Which object a lane hit: kind << kKindShift | index into singles (0),
// block records (1) or planes (2); -1 for none.
inline constexpr int kKindShift = 28;

// Whether this CPU runs the AVX2 packets below (checked once per World: IsaStrategy::widest).
[[nodiscard]] bool avx2_available();
// Whether it runs the AVX-512 (F and DQ) packets of core/simd/world_avx512.cpp
// (nearest16 / occluded16 below; lanes::triangles_nearest16, core/simd/triangle_packets.h).
[[nodiscard]] bool avx512_available();

// The same for packets of n <= 8 rays (core/simd/world_avx2.cpp, built with
// -mavx2; call only where avx2_available()): t[l] and k[l] as nearest()
// leaves them, and occluded()'s mask.
void nearest8(const PacketObject* objects, std::size_t count, const Ray* rays, int n, float* t, std::int32_t* k);
[[nodiscard]] int occluded8(const PacketObject* objects, std::size_t count, const Ray* rays, const float* t_max,
                            int n);
// occluded8 of rays given as arrays (the same answers).
[[nodiscard]] int occluded8(const PacketObject* objects, std::size_t count, const RayArrays& rays,
                            const float* t_max, int n);
// The same for n <= 16 rays (core/simd/world_avx512.cpp, built with -mavx512f
// -mavx512dq; call only where avx512_available()).
void nearest16(const PacketObject* objects, std::size_t count, const Ray* rays, int n, float* t, std::int32_t* k);
[[nodiscard]] int occluded16(const PacketObject* objects, std::size_t count, const Ray* rays, const float* t_max,
                             int n);
[[nodiscard]] int occluded16(const PacketObject* objects, std::size_t count, const RayArrays& rays,
                             const float* t_max, int n);
// nearest16 with each hit's Hit built in the lanes, as AnalyticObjects::make_hit
// builds it bit for bit: out[l] for l < n.
void nearest16_hits(const PacketObject* objects, std::size_t count, const Ray* rays, int n,
                    std::optional<Hit>* out);
// World::intersect and World::occluded of n <= 8 rays through the tree in
// one traversal (core/simd/world_avx2.cpp): the same answers, lane by lane (see
// there). t[l] and k[l] (as kKindShift describes) for the nearest hits;
// the blocked lanes' mask for the shadow rays.
void tree_nearest8(const TreeView& w, const Ray* rays, int n, float* t, std::int32_t* k);
[[nodiscard]] int tree_occluded8(const TreeView& w, const Ray* rays, const float* t_max, int n);

}  // namespace rt::lanes
