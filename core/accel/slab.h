#pragma once
// The slab test of a ray against an axis-aligned box, written once for any
// lane type V of core/simd/lanes.h (F4, F8 in world_avx2.cpp) and used by every
// box test of the core: BoxRay (one ray, a node's four children in the
// lanes), the packet traversals (one child, a ray a lane) and the packet
// path's object boxes. Slack selects the triangle BVHs' conservative form
// (the exit distance scaled by kBoxSlack); the analytic object tree and the
// packet path's object boxes use the exact form.

#include "core/accel/bvh.h"

namespace rt {

// The triangle BVHs' slab tests scale the exit distance by this before
// comparing it with the entry distance: the computed distances carry a few
// ulps of error (Ize 2013 bounds it by 1 + 2 gamma_3, about 1 + 4e-7), and a
// triangle's computed t may lie a little before its box's computed entry;
// 1e-5 covers both, so a box is never culled where its triangle test would
// hit (a ray through a shared edge on a box face included), whatever order
// a traversal visits the boxes in.
inline constexpr float kBoxSlack = 1.00001f;

// The lanes where the entry distance max(n, t_min) is at most the exit
// distance min(f, t_max) (times kBoxSlack with Slack), given each axis's
// entry n[a] and exit f[a]; t_near gets the entry distance. The operation
// order is part of the contract: every caller had exactly this one.
template <bool Slack, class V>
[[gnu::always_inline]] inline V slab_meet(const V* n, const V* f, V t_min, V t_max, V& t_near) {
  t_near = max(max(n[0], n[1]), max(n[2], t_min));
  V t_far = min(min(f[0], f[1]), min(f[2], t_max));
  if constexpr (Slack) t_far = t_far * V::splat(kBoxSlack);
  return le(t_near, t_far);
}

// One box for every lane's ray: lo[a] .. hi[a] on axis a, o and inv the
// rays' origins and clamped reciprocal directions
// (lanes::clamped_reciprocal). min / max of the two planes' distances pick
// the entry and exit planes, since nothing here is NaN (inv is finite and
// non-zero; an unused node slot's empty box is skipped by its caller).
template <bool Slack, class V>
[[gnu::always_inline]] inline V slab_lanes(const float* lo, const float* hi, const V* o, const V* inv, V t_min,
                                           V t_max, V& t_near) {
  V n[3], f[3];
  for (int a = 0; a < 3; ++a) {
    const V t0 = (V::splat(lo[a]) - o[a]) * inv[a];
    const V t1 = (V::splat(hi[a]) - o[a]) * inv[a];
    n[a] = min(t0, t1);
    f[a] = max(t0, t1);
  }
  return slab_meet<Slack>(n, f, t_min, t_max, t_near);
}

// slab_lanes of child slot c of a node (its bounds gathered per axis).
template <bool Slack, class V>
[[gnu::always_inline]] inline V slab_child(const Bvh4Node& node, int c, const V* o, const V* inv, V t_min, V t_max,
                                           V& t_near) {
  const float lo[3] = {node.bounds[0][c], node.bounds[2][c], node.bounds[4][c]};
  const float hi[3] = {node.bounds[1][c], node.bounds[3][c], node.bounds[5][c]};
  return slab_lanes<Slack>(lo, hi, o, inv, t_min, t_max, t_near);
}

}  // namespace rt
