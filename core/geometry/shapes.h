#pragma once
// Ray/shape intersection in object space, written once for the three shapes of
// lecture 1. Each returns the nearest t inside `range`, or +inf for a miss; the
// normal is computed separately, only for the nearest hit of a ray. These are
// the reference: World's queries run core/simd/lanes.h's tests (one per shape, any
// lane width, width 1 the single-ray path), which perform these operations in
// this order lane by lane (tests/core/simd/shape_lanes_test.cpp holds them to it).

#include <cmath>
#include <limits>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "core/geometry/interval.h"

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
