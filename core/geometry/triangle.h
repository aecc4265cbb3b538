#pragma once
// The ray-triangle test, written once for any lane type V of core/simd/lanes.h
// (F4 here, F8 in world_avx2.cpp): the watertight test of Woop, Benthin and
// Wald (2013). The ray is turned so its direction is the local +z axis (a
// permutation of the axes that makes the largest direction component z, then
// a shear), which projects every vertex to 2D with operations on that vertex
// alone; the three edge functions are then 2x2 determinants of those 2D
// vertices.
//
// Why no ray slips between two triangles sharing an edge (P, Q): both
// compute the 2D P and Q with the same operations on the same bits, and the
// edge function of (Q, P) is fl(fl(Px Qy) - fl(Py Qx)) while that of (P, Q)
// is fl(fl(Qx Py) - fl(Qy Px)): the same two products subtracted the other
// way round, so exactly its negation (IEEE rounding is symmetric; rt_core is
// built with -ffp-contract=off, so no FMA changes either product). A point
// is inside when all three edge functions have one sign, zero counting as
// either: a ray through the edge gets the value 0 (both accept) or a value
// of one sign, which is inside on exactly the side the triangles agree on.
// A ray through a shared vertex gets two zero edge functions on every
// triangle of its fan. No double-precision fallback is needed for that
// argument; it only makes the result more accurate for exact zeros, which
// we do not need.
//
// Two ways to hold the ray: RayFixed (the axis permutation known at compile
// time: one ray broadcast to every lane, the lanes being four triangles, or
// a packet whose rays agree on it) and RayPerLane (the permutation per lane
// as masks: any packet). All pick the same vertex coordinates and run the
// same arithmetic, so a (ray, triangle) pair gets the same bits of t either
// way.

#include <cmath>
#include <cstdint>

#include "core/simd/lanes.h"

namespace rt::tri {

// Which world axis becomes the ray's local z: the largest |d| component,
// the lowest axis on a tie; x and y follow cyclically.
[[gnu::always_inline]] inline int dominant_axis(float dx, float dy, float dz) {
  const float ax = std::fabs(dx), ay = std::fabs(dy), az = std::fabs(dz);
  if (ax >= ay && ax >= az) return 0;
  return ay >= az ? 1 : 2;
}

// Rays whose local z axis is world axis KZ in every lane (known at compile
// time, so picking a coordinate costs nothing): one ray broadcast to all
// lanes (the single-ray path, four triangles in the lanes) or a packet that
// agrees on KZ.
template <class V, int KZ>
struct RayFixed {
  static constexpr int kz = KZ;
  static constexpr int kx = KZ == 2 ? 0 : KZ + 1;
  static constexpr int ky = kx == 2 ? 0 : kx + 1;
  V ok[3];       // origin[kx], origin[ky], origin[kz]
  V sx, sy, sz;  // shear: d[kx] / d[kz], d[ky] / d[kz], 1 / d[kz]

  template <int K>
  [[gnu::always_inline]] static V pick(V x, V y, V z) {
    if constexpr (K == 0) {
      return x;
    } else if constexpr (K == 1) {
      return y;
    } else {
      return z;
    }
  }
  [[gnu::always_inline]] V pick_x(V x, V y, V z) const { return pick<kx>(x, y, z); }
  [[gnu::always_inline]] V pick_y(V x, V y, V z) const { return pick<ky>(x, y, z); }
  [[gnu::always_inline]] V pick_z(V x, V y, V z) const { return pick<kz>(x, y, z); }

  // One ray (scalar origin and direction) in every lane.
  static RayFixed broadcast(const float* origin, const float* direction) {
    RayFixed r;
    r.ok[0] = V::splat(origin[kx]);
    r.ok[1] = V::splat(origin[ky]);
    r.ok[2] = V::splat(origin[kz]);
    const float dz = direction[kz];
    r.sx = V::splat(direction[kx] / dz);
    r.sy = V::splat(direction[ky] / dz);
    r.sz = V::splat(1.0f / dz);
    return r;
  }
  // A ray a lane (lanes that agree on KZ).
  static RayFixed lanes(const V* origin, const V* d) {
    RayFixed r;
    r.ok[0] = origin[kx];
    r.ok[1] = origin[ky];
    r.ok[2] = origin[kz];
    r.sx = d[kx] / d[kz];
    r.sy = d[ky] / d[kz];
    r.sz = V::splat(1.0f) / d[kz];
    return r;
  }
};

// One ray a lane: the axis choice as lane masks.
template <class V>
struct RayPerLane {
  V z0, z1;      // lanes whose kz is 0, is 1 (else 2)
  V ok[3];       // origin[kx], origin[ky], origin[kz] per lane
  V sx, sy, sz;

  [[gnu::always_inline]] static V pick(V m0, V m1, V x, V y, V z) {
    return lanes::select(m0, x, lanes::select(m1, y, z));
  }
  // kx = kz + 1 and ky = kz + 2 (mod 3): kx is 0 where kz is 2, 1 where kz is 0.
  [[gnu::always_inline]] V pick_x(V x, V y, V z) const { return pick(z2(), z0, x, y, z); }
  [[gnu::always_inline]] V pick_y(V x, V y, V z) const { return pick(z1, z2(), x, y, z); }
  [[gnu::always_inline]] V pick_z(V x, V y, V z) const { return pick(z0, z1, x, y, z); }
  [[gnu::always_inline]] V z2() const { return andnot(z0 | z1, V::all_ones()); }

  // From direction lanes d[3] and origin lanes o[3].
  static RayPerLane make(const V* origin, const V* d) {
    RayPerLane r;
    const V abs_mask = V::splat(-0.0f);
    const V ax = andnot(abs_mask, d[0]), ay = andnot(abs_mask, d[1]), az = andnot(abs_mask, d[2]);
    r.z0 = le(ay, ax) & le(az, ax);
    r.z1 = andnot(r.z0, le(az, ay));
    r.ok[0] = r.pick_x(origin[0], origin[1], origin[2]);
    r.ok[1] = r.pick_y(origin[0], origin[1], origin[2]);
    r.ok[2] = r.pick_z(origin[0], origin[1], origin[2]);
    const V dz = r.pick_z(d[0], d[1], d[2]);
    r.sx = r.pick_x(d[0], d[1], d[2]) / dz;
    r.sy = r.pick_y(d[0], d[1], d[2]) / dz;
    r.sz = V::splat(1.0f) / dz;
    return r;
  }
};

// A triangle's vertices a, b, c, each as x, y, z lanes.
template <class V>
struct Vertices {
  V a[3], b[3], c[3];
};

// The 2D edge functions and the scaled z of the three vertices.
template <class V>
struct Edges {
  V u, v, w;     // barycentric weights of a, b, c times det
  V det;         // u + v + w
  V t_scaled;    // t times det
};

template <class V, class R>
[[gnu::always_inline]] inline Edges<V> edges(const R& r, const Vertices<V>& tri) {
  auto project = [&](const V* p, V& x, V& y, V& z) {
    const V px = r.pick_x(p[0], p[1], p[2]) - r.ok[0];
    const V py = r.pick_y(p[0], p[1], p[2]) - r.ok[1];
    const V pz = r.pick_z(p[0], p[1], p[2]) - r.ok[2];
    x = px - r.sx * pz;
    y = py - r.sy * pz;
    z = r.sz * pz;
  };
  V ax, ay, az, bx, by, bz, cx, cy, cz;
  project(tri.a, ax, ay, az);
  project(tri.b, bx, by, bz);
  project(tri.c, cx, cy, cz);
  Edges<V> e;
  // edge(P, Q) = Qx Py - Qy Px for the edges (b, c), (c, a), (a, b).
  e.u = cx * by - cy * bx;
  e.v = ax * cy - ay * cx;
  e.w = bx * ay - by * ax;
  e.det = (e.u + e.v) + e.w;
  e.t_scaled = (e.u * az + e.v * bz) + e.w * cz;
  return e;
}

// The lanes' t of the ray on the triangle if t_min < t < t_max and the ray
// meets it (edges included), else +inf. A zero det (zero area as seen along
// the ray, or the ray in the triangle's plane) never hits.
template <class V, class R>
[[gnu::always_inline]] inline V triangle_t(const R& r, const Vertices<V>& tri, V t_min, V t_max) {
  const Edges<V> e = edges(r, tri);
  const V zero = V::zero();
  const V same_sign = (le(zero, e.u) & le(zero, e.v) & le(zero, e.w)) | (le(e.u, zero) & le(e.v, zero) & le(e.w, zero));
  const V nonzero = lt(zero, e.det) | lt(e.det, zero);
  const V t = e.t_scaled / e.det;
  const V hit = same_sign & nonzero & lanes::surrounds(t, t_min, t_max);
  return lanes::select(hit, t, V::splat(__builtin_inff()));
}

// triangle_t for the lanes of `live` (the others get +inf) into `t`, or
// false with `t` untouched when no lane of `live` meets the triangle: a
// packet's leaf triangle that every ray passes skips the division and the
// caller's acceptance. The lanes that do go on get triangle_t's bits.
template <class V, class R>
[[gnu::always_inline]] inline bool triangle_t_any(const R& r, const Vertices<V>& tri, V t_min, V t_max, V live,
                                                  V& t) {
  const Edges<V> e = edges(r, tri);
  const V zero = V::zero();
  const V same_sign = (le(zero, e.u) & le(zero, e.v) & le(zero, e.w)) | (le(e.u, zero) & le(e.v, zero) & le(e.w, zero));
  const V nonzero = lt(zero, e.det) | lt(e.det, zero);
  const V inside = same_sign & nonzero & live;
  if (movemask(inside) == 0) return false;
  const V tt = e.t_scaled / e.det;
  t = lanes::select(inside & lanes::surrounds(tt, t_min, t_max), tt, V::splat(__builtin_inff()));
  return true;
}

// Barycentrics (b1, b2) of b and c where triangle_t hit.
template <class V, class R>
[[gnu::always_inline]] inline void barycentrics(const R& r, const Vertices<V>& tri, V& b1, V& b2) {
  const Edges<V> e = edges(r, tri);
  b1 = e.v / e.det;
  b2 = e.w / e.det;
}

}  // namespace rt::tri
