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

// One object against one ray with the vector's x, y, z lanes holding the
// components (lane 3 is ignored). Same operations as the scalar functions
// above: glm's mat3 * vec3 row r is m[0][r] x + m[1][r] y + m[2][r] z, which
// is lane r of col0 * x + col1 * y + col2 * z, and a dot is (x + y) + z.
namespace rt::shapes {

namespace detail {

inline __m128 negate(__m128 v) { return _mm_xor_ps(v, _mm_set1_ps(-0.0f)); }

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
