#pragma once
// The triangle queries for a packet of rays, one ray a lane, written once
// for any lane type V (F4: triangle_instances_queries.cpp; F8: world_avx2.cpp). Each
// lane gets exactly its single ray's answer (TriangleInstances::nearest):
// the same ray transform, the same per-triangle arithmetic
// (core/geometry/triangle.h), the same acceptance rule (nearer t, or equal t and a
// lower (object, primitive)), and conservative culling, so only the order
// of visits is shared and the rule makes the answer independent of it.

#include <immintrin.h>

#include <cstdint>
#include <cstring>

#include "core/accel/bvh_traverse.h"
#include "core/simd/lanes.h"
#include "core/accel/mesh_instance.h"
#include "core/geometry/triangle.h"

namespace rt::tri {

// Per lane: the best t so far and what it is (int32 bits): object,
// primitive, instance (-1: not a triangle) and the instance's triangle.
template <class V>
struct PacketBest {
  V t, object, primitive, instance, record;
};

template <class V>
[[gnu::always_inline]] inline V int_lanes(std::uint32_t x) {
  return V::index(static_cast<std::int32_t>(x));
}

// Takes t where it beats the lane's best (lanes of `live` only).
template <class V>
[[gnu::always_inline]] inline void accept(PacketBest<V>& b, V t, std::uint32_t object, std::uint32_t primitive,
                                          std::int32_t instance, std::uint32_t record, V live) {
  V closer = lt(t, b.t) & live;
  const int tie = movemask(eq(t, b.t) & lt(t, V::splat(__builtin_inff())) & live);  // a miss is +inf
  if (tie != 0) [[unlikely]] {
    alignas(32) float of[V::kWidth], pf[V::kWidth];
    store(of, b.object);
    store(pf, b.primitive);
    int wins = 0;
    for (int l = 0; l < V::kWidth; ++l) {
      if (((tie >> l) & 1) == 0) continue;
      std::uint32_t bo, bp;
      std::memcpy(&bo, &of[l], 4);
      std::memcpy(&bp, &pf[l], 4);
      if (object < bo || (object == bo && primitive < bp)) wins |= 1 << l;
    }
    closer = closer | V::from_mask(wins);
  }
  b.t = lanes::select(closer, t, b.t);
  b.object = lanes::select(closer, int_lanes<V>(object), b.object);
  b.primitive = lanes::select(closer, int_lanes<V>(primitive), b.primitive);
  b.instance = lanes::select(closer, V::index(instance), b.instance);
  b.record = lanes::select(closer, int_lanes<V>(record), b.record);
}

// Leaf slot j's vertices in every lane, and its mesh index.
template <class V>
[[gnu::always_inline]] inline Vertices<V> broadcast(const MeshInstance& mi, std::uint32_t j, std::uint32_t& prim) {
  Vertices<V> v;
  if (mi.blocks != nullptr) {
    const TriangleBlock& blk = mi.blocks[j / 4];
    const std::uint32_t lane = j % 4;
    for (int a = 0; a < 3; ++a) {
      v.a[a] = V::splat(blk.v[a][lane]);
      v.b[a] = V::splat(blk.v[3 + a][lane]);
      v.c[a] = V::splat(blk.v[6 + a][lane]);
    }
    prim = blk.prim[lane];
    return v;
  }
  const TriangleRecord& rec = mi.records[j];
  prim = rec.prim;
  const glm::vec3& a = mi.positions[rec.v[0]];
  const glm::vec3& b = mi.positions[rec.v[1]];
  const glm::vec3& c = mi.positions[rec.v[2]];
  for (int k = 0; k < 3; ++k) {
    v.a[k] = V::splat(a[k]);
    v.b[k] = V::splat(b[k]);
    v.c[k] = V::splat(c[k]);
  }
  return v;
}

// Indexed leaves: the vertices of slots [f, f + n) requested before the
// first is tested, so that their cache misses overlap (each triangle's
// loads wait on its record otherwise).
template <class V>
[[gnu::always_inline]] inline void prefetch_leaf(const MeshInstance& mi, std::uint32_t f, std::uint32_t n) {
  if (mi.records == nullptr) return;
  for (std::uint32_t j = f; j < f + n; ++j) {
    for (int k = 0; k < 3; ++k) _mm_prefetch(reinterpret_cast<const char*>(&mi.positions[mi.records[j].v[k]]), _MM_HINT_T0);
  }
}

// The lanes' rays in the instance's object space, and which lanes' local z
// axis is world x (z0) or y (z1), as RayPerLane::make decides.
template <class V>
struct InstanceRays {
  traverse::BoxLanes<V> box;
  V o[3], d[3];
  int z0, z1;
};

// fn(ray) with the fastest kernel ray the lanes of `live` allow: RayFixed
// when they agree on the dominant axis, else RayPerLane. Only that one is
// built (its divisions are a good part of entering an instance).
template <class V, class Fn>
[[gnu::always_inline]] inline void with_lane_ray(const InstanceRays<V>& ir, V live, Fn&& fn) {
  const int all = movemask(live), z0 = ir.z0 & all, z1 = ir.z1 & all;
  if (z0 == all) {
    fn(RayFixed<V, 0>::lanes(ir.o, ir.d));
  } else if (z1 == all) {
    fn(RayFixed<V, 1>::lanes(ir.o, ir.d));
  } else if ((z0 | z1) == 0) {
    fn(RayFixed<V, 2>::lanes(ir.o, ir.d));
  } else {
    fn(RayPerLane<V>::make(ir.o, ir.d));
  }
}

template <class V>
[[gnu::always_inline]] inline InstanceRays<V> instance_rays(const MeshInstance& mi, const lanes::RayLanes<V>& r) {
  InstanceRays<V> out;
  V o[3], d[3];
  if (mi.identity) {
    for (int a = 0; a < 3; ++a) {
      o[a] = r.o[a];
      d[a] = r.d[a];
    }
  } else {
    to_object<V>(mi, r.o, r.d, o, d);
  }
  for (int a = 0; a < 3; ++a) {
    out.box.o[a] = o[a];
    out.box.inv[a] = lanes::clamped_reciprocal(d[a]);
    out.o[a] = o[a];
    out.d[a] = d[a];
  }
  // RayPerLane::make's masks.
  const V abs_mask = V::splat(-0.0f);
  const V ax = andnot(abs_mask, d[0]), ay = andnot(abs_mask, d[1]), az = andnot(abs_mask, d[2]);
  const V z0 = le(ay, ax) & le(az, ax);
  out.z0 = movemask(z0);
  out.z1 = movemask(andnot(z0, le(az, ay)));
  return out;
}

// Nearest triangle hits of the lanes in `valid`, into `best` (which holds
// each lane's best so far, e.g. an analytic object's hit).
template <class V>
inline void nearest_packet(const TriangleView& w, const lanes::RayLanes<V>& r, V valid, PacketBest<V>& best) {
  const traverse::BoxLanes<V> top{{r.o[0], r.o[1], r.o[2]}, {r.inv[0], r.inv[1], r.inv[2]}};
  const V zero = V::zero(), inf = V::splat(__builtin_inff());
  traverse::nearest_n(w.top, top, valid, best.t, [&](std::uint32_t code, V live) {
    const std::uint32_t first = code & kFirstMask, count = (code & ~kLeafBit) >> kCountShift;
    for (std::uint32_t k = first; k < first + count; ++k) {
      const MeshInstance& mi = w.instances[k];
      const InstanceRays<V> ir = instance_rays(mi, r);
      with_lane_ray(ir, live, [&](const auto& tr) {
        traverse::nearest_n(mi.nodes, ir.box, live, best.t, [&](std::uint32_t leaf, V lanes_in) {
          const std::uint32_t f = leaf & kFirstMask, n = (leaf & ~kLeafBit) >> kCountShift;
          prefetch_leaf<V>(mi, f, n);
          for (std::uint32_t j = f; j < f + n; ++j) {
            std::uint32_t prim;
            V t;
            if (!triangle_t_any(tr, broadcast<V>(mi, j, prim), zero, inf, lanes_in, t)) continue;
            const std::uint32_t object = mi.group ? mi.object + prim : mi.object;
            const std::uint32_t primitive = mi.group ? 0u : prim;
            accept(best, t, object, primitive, static_cast<std::int32_t>(k), prim, lanes_in);
          }
        });
      });
    }
  });
}

// The lanes of `all` blocked by a triangle with 0 < t < t_max, given those
// already blocked.
template <class V>
inline int occluded_packet(const TriangleView& w, const lanes::RayLanes<V>& r, V t_max, int all, int blocked) {
  const traverse::BoxLanes<V> top{{r.o[0], r.o[1], r.o[2]}, {r.inv[0], r.inv[1], r.inv[2]}};
  const V zero = V::zero();
  traverse::any_n(w.top, top, V::from_mask(all & ~blocked), t_max, all, blocked, [&](std::uint32_t code, V live) {
    const std::uint32_t first = code & kFirstMask, count = (code & ~kLeafBit) >> kCountShift;
    for (std::uint32_t k = first; k < first + count; ++k) {
      const MeshInstance& mi = w.instances[k];
      const InstanceRays<V> ir = instance_rays(mi, r);
      with_lane_ray(ir, live, [&](const auto& tr) {
        traverse::any_n(mi.nodes, ir.box, live, t_max, all, blocked, [&](std::uint32_t leaf, V lanes_in) {
          const std::uint32_t f = leaf & kFirstMask, n = (leaf & ~kLeafBit) >> kCountShift;
          prefetch_leaf<V>(mi, f, n);
          for (std::uint32_t j = f; j < f + n; ++j) {
            std::uint32_t prim;
            V t;
            if (!triangle_t_any(tr, broadcast<V>(mi, j, prim), zero, t_max, lanes_in, t)) continue;
            blocked |= movemask(lt(t, t_max) & lanes_in);
            if ((blocked & all) == all) return;
          }
        });
      });
      if ((blocked & all) == all) return;
    }
  });
  return blocked & all;
}

}  // namespace rt::tri

namespace rt::lanes {

// nearest_packet / occluded_packet for n <= 8 rays (core/simd/world_avx2.cpp,
// built with -mavx2; call only where avx2_available()). The best-so-far
// arrays (8 entries each, int32 bits as PacketBest) are read and updated;
// the blocked lanes' mask is returned.
void triangles_nearest8(const TriangleView& w, const Ray* rays, int n, float* t, std::int32_t* object,
                        std::int32_t* primitive, std::int32_t* instance, std::int32_t* record);
[[nodiscard]] int triangles_occluded8(const TriangleView& w, const Ray* rays, const float* t_max, int n,
                                      int blocked);
// The same for n <= 16 rays, arrays of 16 (core/simd/world_avx512.cpp, built
// with -mavx512f -mavx512dq; call only where avx512_available()).
void triangles_nearest16(const TriangleView& w, const Ray* rays, int n, float* t, std::int32_t* object,
                         std::int32_t* primitive, std::int32_t* instance, std::int32_t* record);
[[nodiscard]] int triangles_occluded16(const TriangleView& w, const Ray* rays, const float* t_max, int n,
                                       int blocked);

}  // namespace rt::lanes
