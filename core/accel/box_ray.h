#pragma once
// One ray prepared for the 4-wide slab test of a Bvh4Node (the single-ray
// traversals of the object tree and of the triangle BVHs).

#include <immintrin.h>

#include <cstdint>

#include "core/accel/bvh.h"
#include "core/simd/lanes.h"
#include "core/geometry/ray.h"
#include "core/accel/slab.h"

namespace rt {

// kBoxSlack: core/accel/slab.h.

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
  // meets inside [t_min, t_max] (Slack: the exit distance, t_max included,
  // scaled by kBoxSlack, the triangle BVHs' conservative test). The
  // sign-ordered rows give each axis's entry and exit planes, then
  // slab_meet (core/accel/slab.h) as for every other box test.
  template <bool Slack>
  [[gnu::always_inline]] int test_children(const Bvh4Node& n, __m128 t_min, __m128 t_max, __m128& t_near) const {
    using lanes::F4;
    F4 near[3], far[3];
    for (int a = 0; a < 3; ++a) {
      near[a] = F4{_mm_mul_ps(_mm_sub_ps(row(n, near_offset[a]), o[a]), inv[a])};
      far[a] = F4{_mm_mul_ps(_mm_sub_ps(row(n, far_offset[a]), o[a]), inv[a])};
    }
    F4 t_near4;
    const F4 hit = slab_meet<Slack>(near, far, F4{t_min}, F4{t_max}, t_near4);
    t_near = t_near4.v;
    return movemask(hit);
  }
};

}  // namespace rt
