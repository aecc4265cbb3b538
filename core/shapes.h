#pragma once
// Ray/shape intersection in object space, written once for the three shapes of
// lecture 1. Each returns the nearest t inside `range`, or +inf for a miss; the
// normal is computed separately, only for the nearest hit of a ray.

#include <immintrin.h>

#include <cmath>
#include <limits>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "core/interval.h"

namespace rt::shapes {

inline constexpr float kMiss = std::numeric_limits<float>::infinity();

// Plane through the origin with normal n: dot(n, o + t d) = 0.
[[nodiscard]] inline float intersect_plane(const glm::vec3& n, const glm::vec3& o,
                                           const glm::vec3& d, Interval range) {
  const float t = -glm::dot(n, o) / glm::dot(n, d);
  return range.surrounds(t) ? t : kMiss;  // NaN and inf (parallel ray) fail surrounds()
}

// Ellipsoid |x / r| = 1, given 1 / r to avoid divisions per ray.
[[nodiscard]] inline float intersect_ellipsoid(const glm::vec3& inv_r, const glm::vec3& o,
                                               const glm::vec3& d, Interval range) {
  const glm::vec3 os = o * inv_r;
  const glm::vec3 ds = d * inv_r;
  const float a = glm::dot(ds, ds);
  const float b = glm::dot(os, ds);
  const float c = glm::dot(os, os) - 1.0f;
  const float disc = b * b - a * c;
  if (!(disc >= 0.0f)) return kMiss;
  const float s = std::sqrt(disc);
  const float t1 = (-b - s) / a;
  if (range.surrounds(t1)) return t1;
  const float t2 = (-b + s) / a;
  return range.surrounds(t2) ? t2 : kMiss;
}

// std::fmax / std::fmin exactly (a NaN operand yields the other one; equal
// operands yield b, like glibc's maxss-based versions), but inline: the libm
// calls cost more than the rest of a box test.
[[nodiscard]] inline float fmax_inline(float a, float b) {
  if (b != b) return a;  // NOLINT(misc-redundant-expression): the NaN test
  return a > b ? a : b;
}
[[nodiscard]] inline float fmin_inline(float a, float b) {
  if (b != b) return a;  // NOLINT(misc-redundant-expression): the NaN test
  return a < b ? a : b;
}

// Box |x| <= s by slabs; inv_d = 1 / d (infinite components are fine).
[[nodiscard]] inline float intersect_box(const glm::vec3& s, const glm::vec3& o,
                                         const glm::vec3& inv_d, Interval range) {
  const glm::vec3 t1 = (-s - o) * inv_d;
  const glm::vec3 t2 = (s - o) * inv_d;
  const glm::vec3 lo = glm::min(t1, t2);
  const glm::vec3 hi = glm::max(t1, t2);
  const float t_near = fmax_inline(fmax_inline(lo.x, lo.y), lo.z);
  const float t_far = fmin_inline(fmin_inline(hi.x, hi.y), hi.z);
  if (t_near > t_far) return kMiss;
  if (range.surrounds(t_near)) return t_near;
  return range.surrounds(t_far) ? t_far : kMiss;
}

// Outward normals in object space (not normalised for the ellipsoid).
[[nodiscard]] inline glm::vec3 ellipsoid_normal(const glm::vec3& p, const glm::vec3& inv_r) {
  return p * inv_r * inv_r;
}

// The axis of the largest component of p / s, with its sign: the face hit.
[[nodiscard]] inline glm::vec3 box_normal(const glm::vec3& p, const glm::vec3& s) {
  const glm::vec3 q = p / s;
  const glm::vec3 a = glm::abs(q);
  if (a.x >= a.y && a.x >= a.z) return {std::copysign(1.0f, q.x), 0.0f, 0.0f};
  if (a.y >= a.z) return {0.0f, std::copysign(1.0f, q.y), 0.0f};
  return {0.0f, 0.0f, std::copysign(1.0f, q.z)};
}

}  // namespace rt::shapes

// Four objects of one shape against one ray, one per SSE lane. Every lane
// performs exactly the operations of the scalar functions above, in the same
// order (glm's mat3 * vec3 is m[0] v.x + m[1] v.y + m[2] v.z row by row, its
// dot is (x + y) + z), and SSE arithmetic is IEEE single precision like the
// scalar code, so each lane's t is bit-identical to the scalar result; the
// early returns become masks. Lanes are SoA: m[c * 3 + r] holds to_local[c][r].
namespace rt::shapes {

struct Lanes4 {
  __m128 m[9];         // world -> object rotation
  __m128 position[3];  // an unused lane has NaN here, which misses every ray
  __m128 size[3];      // ellipsoid: 1 / radii; box: half sizes
};

// A ray in every lane.
struct Ray4 {
  __m128 o[3];
  __m128 d[3];
};

namespace detail {

inline __m128 mat_row(const __m128* m, int r, __m128 x, __m128 y, __m128 z) {
  return _mm_add_ps(_mm_add_ps(_mm_mul_ps(m[r], x), _mm_mul_ps(m[3 + r], y)), _mm_mul_ps(m[6 + r], z));
}

inline __m128 surrounds(__m128 t, __m128 lo, __m128 hi) {
  return _mm_and_ps(_mm_cmplt_ps(lo, t), _mm_cmplt_ps(t, hi));
}

// mask ? a : b
inline __m128 select(__m128 mask, __m128 a, __m128 b) {
  return _mm_or_ps(_mm_and_ps(mask, a), _mm_andnot_ps(mask, b));
}

// std::fmax / std::fmin: a NaN operand yields the other one. maxps returns
// its second operand when either is NaN, so only a NaN b needs fixing.
inline __m128 fmax(__m128 a, __m128 b) { return select(_mm_cmpunord_ps(b, b), a, _mm_max_ps(a, b)); }
inline __m128 fmin(__m128 a, __m128 b) { return select(_mm_cmpunord_ps(b, b), a, _mm_min_ps(a, b)); }

inline __m128 negate(__m128 v) { return _mm_xor_ps(v, _mm_set1_ps(-0.0f)); }

}  // namespace detail

// intersect_ellipsoid for four ellipsoids; t_min/t_max as Interval's bounds.
[[nodiscard]] [[gnu::always_inline]] inline __m128 intersect_ellipsoid4(const Lanes4& e, const Ray4& r, __m128 t_min, __m128 t_max) {
  using namespace detail;
  const __m128 wx = _mm_sub_ps(r.o[0], e.position[0]);
  const __m128 wy = _mm_sub_ps(r.o[1], e.position[1]);
  const __m128 wz = _mm_sub_ps(r.o[2], e.position[2]);
  const __m128 osx = _mm_mul_ps(mat_row(e.m, 0, wx, wy, wz), e.size[0]);
  const __m128 osy = _mm_mul_ps(mat_row(e.m, 1, wx, wy, wz), e.size[1]);
  const __m128 osz = _mm_mul_ps(mat_row(e.m, 2, wx, wy, wz), e.size[2]);
  const __m128 dsx = _mm_mul_ps(mat_row(e.m, 0, r.d[0], r.d[1], r.d[2]), e.size[0]);
  const __m128 dsy = _mm_mul_ps(mat_row(e.m, 1, r.d[0], r.d[1], r.d[2]), e.size[1]);
  const __m128 dsz = _mm_mul_ps(mat_row(e.m, 2, r.d[0], r.d[1], r.d[2]), e.size[2]);
  const __m128 a = _mm_add_ps(_mm_add_ps(_mm_mul_ps(dsx, dsx), _mm_mul_ps(dsy, dsy)), _mm_mul_ps(dsz, dsz));
  const __m128 b = _mm_add_ps(_mm_add_ps(_mm_mul_ps(osx, dsx), _mm_mul_ps(osy, dsy)), _mm_mul_ps(osz, dsz));
  const __m128 c = _mm_sub_ps(
      _mm_add_ps(_mm_add_ps(_mm_mul_ps(osx, osx), _mm_mul_ps(osy, osy)), _mm_mul_ps(osz, osz)), _mm_set1_ps(1.0f));
  const __m128 disc = _mm_sub_ps(_mm_mul_ps(b, b), _mm_mul_ps(a, c));
  // A negative (or NaN) discriminant makes s, t1 and t2 NaN, which no
  // interval surrounds: the scalar early return, as a mask.
  const __m128 s = _mm_sqrt_ps(disc);
  const __m128 nb = negate(b);
  const __m128 t1 = _mm_div_ps(_mm_sub_ps(nb, s), a);
  const __m128 t2 = _mm_div_ps(_mm_add_ps(nb, s), a);
  const __m128 miss = _mm_set1_ps(kMiss);
  return select(surrounds(t1, t_min, t_max), t1, select(surrounds(t2, t_min, t_max), t2, miss));
}

// intersect_box for four boxes.
[[nodiscard]] [[gnu::always_inline]] inline __m128 intersect_box4(const Lanes4& b, const Ray4& r, __m128 t_min, __m128 t_max) {
  using namespace detail;
  const __m128 wx = _mm_sub_ps(r.o[0], b.position[0]);
  const __m128 wy = _mm_sub_ps(r.o[1], b.position[1]);
  const __m128 wz = _mm_sub_ps(r.o[2], b.position[2]);
  const __m128 one = _mm_set1_ps(1.0f);
  __m128 lo[3], hi[3];
  for (int k = 0; k < 3; ++k) {
    const __m128 o = mat_row(b.m, k, wx, wy, wz);
    const __m128 inv_d = _mm_div_ps(one, mat_row(b.m, k, r.d[0], r.d[1], r.d[2]));
    const __m128 t1 = _mm_mul_ps(_mm_sub_ps(negate(b.size[k]), o), inv_d);
    const __m128 t2 = _mm_mul_ps(_mm_sub_ps(b.size[k], o), inv_d);
    lo[k] = _mm_min_ps(t2, t1);  // glm::min(t1, t2) = t2 < t1 ? t2 : t1
    hi[k] = _mm_max_ps(t2, t1);  // glm::max(t1, t2) = t1 < t2 ? t2 : t1
  }
  const __m128 t_near = fmax(fmax(lo[0], lo[1]), lo[2]);
  const __m128 t_far = fmin(fmin(hi[0], hi[1]), hi[2]);
  const __m128 miss = _mm_set1_ps(kMiss);
  const __m128 t = select(surrounds(t_near, t_min, t_max), t_near,
                          select(surrounds(t_far, t_min, t_max), t_far, miss));
  return select(_mm_cmpgt_ps(t_near, t_far), miss, t);
}

}  // namespace rt::shapes

// One object against one ray with the vector's x, y, z lanes holding the
// components (lane 3 is ignored). Same operations as the scalar functions
// above: glm's mat3 * vec3 row r is m[0][r] x + m[1][r] y + m[2][r] z, which
// is lane r of col0 * x + col1 * y + col2 * z, and a dot is (x + y) + z.
namespace rt::shapes {

namespace detail {

[[nodiscard]] inline float dot3(__m128 a, __m128 b) {
  const __m128 t = _mm_mul_ps(a, b);
  const __m128 xy = _mm_add_ss(t, _mm_shuffle_ps(t, t, _MM_SHUFFLE(1, 1, 1, 1)));
  return _mm_cvtss_f32(_mm_add_ss(xy, _mm_movehl_ps(t, t)));
}

template <int i>
[[nodiscard]] inline __m128 splat(__m128 v) {
  return _mm_shuffle_ps(v, v, _MM_SHUFFLE(i, i, i, i));
}

}  // namespace detail

// A rotation's columns as vectors (to_local[c] in lanes 0..2).
struct Columns {
  __m128 c0, c1, c2;
};

[[nodiscard]] inline __m128 rotate(const Columns& m, __m128 x, __m128 y, __m128 z) {
  return _mm_add_ps(_mm_add_ps(_mm_mul_ps(m.c0, x), _mm_mul_ps(m.c1, y)), _mm_mul_ps(m.c2, z));
}

// intersect_ellipsoid with o, d and inv_r as vectors.
[[nodiscard]] [[gnu::always_inline]] inline float intersect_ellipsoid1(__m128 inv_r, __m128 o, __m128 d,
                                                                         Interval range) {
  const __m128 os = _mm_mul_ps(o, inv_r);
  const __m128 ds = _mm_mul_ps(d, inv_r);
  const float a = detail::dot3(ds, ds);
  const float b = detail::dot3(os, ds);
  const float c = detail::dot3(os, os) - 1.0f;
  const float disc = b * b - a * c;
  if (!(disc >= 0.0f)) return kMiss;
  const float s = std::sqrt(disc);
  const float t1 = (-b - s) / a;
  if (range.surrounds(t1)) return t1;
  const float t2 = (-b + s) / a;
  return range.surrounds(t2) ? t2 : kMiss;
}

// intersect_box with s, o and inv_d as vectors.
[[nodiscard]] [[gnu::always_inline]] inline float intersect_box1(__m128 s, __m128 o, __m128 inv_d,
                                                                   Interval range) {
  const __m128 t1 = _mm_mul_ps(_mm_sub_ps(detail::negate(s), o), inv_d);
  const __m128 t2 = _mm_mul_ps(_mm_sub_ps(s, o), inv_d);
  const __m128 lo = _mm_min_ps(t2, t1);  // glm::min(t1, t2)
  const __m128 hi = _mm_max_ps(t2, t1);  // glm::max(t1, t2)
  const float t_near = fmax_inline(fmax_inline(_mm_cvtss_f32(lo), _mm_cvtss_f32(detail::splat<1>(lo))),
                                   _mm_cvtss_f32(_mm_movehl_ps(lo, lo)));
  const float t_far = fmin_inline(fmin_inline(_mm_cvtss_f32(hi), _mm_cvtss_f32(detail::splat<1>(hi))),
                                  _mm_cvtss_f32(_mm_movehl_ps(hi, hi)));
  if (t_near > t_far) return kMiss;
  if (range.surrounds(t_near)) return t_near;
  return range.surrounds(t_far) ? t_far : kMiss;
}

}  // namespace rt::shapes
