#pragma once
// One ray prepared for the 4-wide slab test of a Bvh4Node (the single-ray
// traversals of the object tree and of the triangle BVHs).

#include <immintrin.h>

#include <cstdint>

#include "core/bvh.h"
#include "core/ray.h"

namespace rt {

// The triangle BVHs' slab tests scale the exit distance by this before
// comparing it with the entry distance: the computed distances carry a few
// ulps of error (Ize 2013 bounds it by 1 + 2 gamma_3, about 1 + 4e-7), and a
// triangle's computed t may lie a little before its box's computed entry;
// 1e-5 covers both, so a box is never culled where its triangle test would
// hit (a ray through a shared edge on a box face included), whatever order
// a traversal visits the boxes in.
inline constexpr float kBoxSlack = 1.00001f;

// A ray prepared for the 4-wide slab test: origin and reciprocal direction in
// every lane, and per axis which bounds row is the entry plane. Zero
// direction components get a huge finite reciprocal so no lane computes
// 0 * inf; the empty box (lo = +inf, hi = -inf) then misses on every axis.
struct BoxRay {
  __m128 o[3];
  __m128 inv[3];
  std::uint32_t near_offset[3];  // byte offset of the entry plane's row in Bvh4Node::bounds
  std::uint32_t far_offset[3];

  explicit BoxRay(const Ray& r) {
    const __m128 d = _mm_setr_ps(r.direction.x, r.direction.y, r.direction.z, 1.0f);
    __m128 inv_d = _mm_div_ps(_mm_set1_ps(1.0f), d);
    // Clamp to +-1e30 keeping the sign (also turns +-inf from a zero component into +-1e30).
    const __m128 sign = _mm_and_ps(inv_d, _mm_set1_ps(-0.0f));
    inv_d = _mm_or_ps(_mm_min_ps(_mm_andnot_ps(_mm_set1_ps(-0.0f), inv_d), _mm_set1_ps(1e30f)), sign);
    const auto negative = static_cast<std::uint32_t>(_mm_movemask_ps(inv_d));
    alignas(16) float f[4];
    _mm_store_ps(f, inv_d);
    constexpr std::uint32_t kRow = sizeof(Bvh4Node::bounds[0]);
    for (std::uint32_t a = 0; a < 3; ++a) {
      o[a] = _mm_set1_ps(r.origin[a]);
      inv[a] = _mm_set1_ps(f[a]);
      const std::uint32_t neg = (negative >> a) & 1u;
      near_offset[a] = (a * 2 + neg) * kRow;
      far_offset[a] = (a * 2 + (neg ^ 1u)) * kRow;
    }
  }

  static __m128 row(const Bvh4Node& n, std::uint32_t offset) {
    return _mm_load_ps(reinterpret_cast<const float*>(reinterpret_cast<const char*>(n.bounds) + offset));
  }

  // Entry distances of the four children, and the mask of those the ray
  // meets inside [t_min, t_max].
  int test(const Bvh4Node& n, __m128 t_min, __m128 t_max, __m128& t_near) const {
    const __m128 nx = _mm_mul_ps(_mm_sub_ps(row(n, near_offset[0]), o[0]), inv[0]);
    const __m128 ny = _mm_mul_ps(_mm_sub_ps(row(n, near_offset[1]), o[1]), inv[1]);
    const __m128 nz = _mm_mul_ps(_mm_sub_ps(row(n, near_offset[2]), o[2]), inv[2]);
    const __m128 fx = _mm_mul_ps(_mm_sub_ps(row(n, far_offset[0]), o[0]), inv[0]);
    const __m128 fy = _mm_mul_ps(_mm_sub_ps(row(n, far_offset[1]), o[1]), inv[1]);
    const __m128 fz = _mm_mul_ps(_mm_sub_ps(row(n, far_offset[2]), o[2]), inv[2]);
    t_near = _mm_max_ps(_mm_max_ps(nx, ny), _mm_max_ps(nz, t_min));
    const __m128 t_far = _mm_min_ps(_mm_min_ps(fx, fy), _mm_min_ps(fz, t_max));
    return _mm_movemask_ps(_mm_cmple_ps(t_near, t_far));
  }

  // test() with the exit distance (t_max included) scaled by kBoxSlack: the
  // triangle BVHs' conservative test (see kBoxSlack).
  int test_slack(const Bvh4Node& n, __m128 t_min, __m128 t_max, __m128& t_near) const {
    const __m128 nx = _mm_mul_ps(_mm_sub_ps(row(n, near_offset[0]), o[0]), inv[0]);
    const __m128 ny = _mm_mul_ps(_mm_sub_ps(row(n, near_offset[1]), o[1]), inv[1]);
    const __m128 nz = _mm_mul_ps(_mm_sub_ps(row(n, near_offset[2]), o[2]), inv[2]);
    const __m128 fx = _mm_mul_ps(_mm_sub_ps(row(n, far_offset[0]), o[0]), inv[0]);
    const __m128 fy = _mm_mul_ps(_mm_sub_ps(row(n, far_offset[1]), o[1]), inv[1]);
    const __m128 fz = _mm_mul_ps(_mm_sub_ps(row(n, far_offset[2]), o[2]), inv[2]);
    t_near = _mm_max_ps(_mm_max_ps(nx, ny), _mm_max_ps(nz, t_min));
    const __m128 t_far = _mm_mul_ps(_mm_min_ps(_mm_min_ps(fx, fy), _mm_min_ps(fz, t_max)), _mm_set1_ps(kBoxSlack));
    return _mm_movemask_ps(_mm_cmple_ps(t_near, t_far));
  }
};

}  // namespace rt
