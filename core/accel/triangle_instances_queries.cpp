// TriangleInstances, queries: single rays with four triangles in SSE lanes
// through the top tree and each instance's BVH; the batch queries in
// packets of 16 (AVX-512), 8 (AVX2) or 4 coherent rays (the walks of
// core/simd/triangle_packets.h), the others ray by ray.
#include <immintrin.h>

#include <algorithm>
#include <cassert>
#include <bit>
#include <cmath>
#include <cstring>
#include <limits>

#include <glm/geometric.hpp>

#include "core/accel/bvh_traverse.h"
#include "core/accel/box_ray.h"
#include "core/accel/triangle_instances.h"
#include "core/geometry/interval.h"
#include "core/geometry/triangle.h"
#include "core/simd/triangle_packets.h"

namespace rt {
namespace {

using lanes::F4;

// A vec3 into an SSE register without reading past it (x, y by one 8-byte
// load, z by a 4-byte one): the positions array may end right after it.
// The 8 bytes go through memcpy: a vec3 is only 4-byte aligned, and
// _mm_load_sd's double* promises 8 (UBSan: misaligned load); the compiler
// still emits one movsd.
[[gnu::always_inline]] inline __m128 load3(const glm::vec3& p) {
  double xy_bits;
  std::memcpy(&xy_bits, &p.x, sizeof xy_bits);
  const __m128 xy = _mm_castpd_ps(_mm_set_sd(xy_bits));
  return _mm_movelh_ps(xy, _mm_load_ss(&p.z));
}

// The vertices of records rec[0 .. count) in lanes (count <= 4; the rest
// repeat the last, and their answers are dropped).
[[gnu::always_inline]] inline tri::Vertices<F4> gather(const MeshInstance& mi, const TriangleRecord* rec, int count) {
  tri::Vertices<F4> v;
  for (int k = 0; k < 3; ++k) {
    __m128 r[4];
    for (int l = 0; l < 4; ++l) r[l] = load3(mi.positions[rec[std::min(l, count - 1)].v[k]]);
    _MM_TRANSPOSE4_PS(r[0], r[1], r[2], r[3]);
    F4* out = k == 0 ? v.a : k == 1 ? v.b : v.c;
    for (int a = 0; a < 3; ++a) out[a] = F4{r[a]};
  }
  return v;
}

// fn(vertices, lanes, prim, stride) for the leaf's slots [f, f + n) four
// lanes at a time (prim[l * stride] is lane l's mesh index); stops when fn
// returns true, and returns whether it did.
template <class Fn>
[[gnu::always_inline]] inline bool leaf_chunks(const MeshInstance& mi, std::uint32_t f, std::uint32_t n, Fn&& fn) {
  if (mi.blocks != nullptr) {
    const std::uint32_t end = f + n;
    for (std::uint32_t b = f / 4; b * 4 < end; ++b) {
      const TriangleBlock& blk = mi.blocks[b];
      const std::uint32_t lo = std::max(f, b * 4) - b * 4, hi = std::min(end, b * 4 + 4) - b * 4;
      const int mask = ((1 << hi) - 1) & ~((1 << lo) - 1);
      tri::Vertices<F4> v;
      for (int a = 0; a < 3; ++a) {
        v.a[a] = F4{_mm_load_ps(blk.v[a])};
        v.b[a] = F4{_mm_load_ps(blk.v[3 + a])};
        v.c[a] = F4{_mm_load_ps(blk.v[6 + a])};
      }
      if (fn(v, mask, blk.prim, 1)) return true;
    }
    return false;
  }
  for (std::uint32_t c = 0; c < n; c += 4) {
    const int m = static_cast<int>(std::min(4u, n - c));
    const TriangleRecord* rec = mi.records + f + c;
    if (fn(gather(mi, rec, m), (1 << m) - 1, &rec->prim, 4)) return true;
  }
  return false;
}

[[gnu::always_inline]] inline Ray local_ray(const MeshInstance& mi, const Ray& ray) {
  if (mi.identity) return ray;
  Ray local;
  to_object<float>(mi, &ray.origin.x, &ray.direction.x, &local.origin.x, &local.direction.x);
  return local;
}

// Whether (object, primitive) at t beats `best`.
[[gnu::always_inline]] inline bool beats(float t, std::uint32_t object, std::uint32_t primitive, float best_t,
                                         std::uint32_t best_object, std::uint32_t best_primitive) {
  return t < best_t || (t == best_t && (object < best_object || (object == best_object && primitive < best_primitive)));
}

// fn(ray) with the ray's RayFixed for its dominant axis (three kernels).
template <class Fn>
[[gnu::always_inline]] inline auto with_fixed_ray(const Ray& r, Fn&& fn) {
  switch (tri::dominant_axis(r.direction.x, r.direction.y, r.direction.z)) {
    case 0: return fn(tri::RayFixed<F4, 0>::broadcast(&r.origin.x, &r.direction.x));
    case 1: return fn(tri::RayFixed<F4, 1>::broadcast(&r.origin.x, &r.direction.x));
    default: return fn(tri::RayFixed<F4, 2>::broadcast(&r.origin.x, &r.direction.x));
  }
}

// Whether rays [0, m) share their direction's octant and dominant axis:
// only then does a packet beat its rays one by one (measured on random rays
// through a 328k-triangle sphere: 8-ray packets 1.6x slower than single
// rays; docs/PERFORMANCE.md).
// The rule ray by ray (what the SSE form below computes, checked against
// it in debug builds).
[[maybe_unused]] bool coherent_scalar(const Ray* rays, int m) {
  auto key = [](const Ray& r) {
    return (std::signbit(r.direction.x) ? 1 : 0) | (std::signbit(r.direction.y) ? 2 : 0) |
           (std::signbit(r.direction.z) ? 4 : 0) | tri::dominant_axis(r.direction.x, r.direction.y, r.direction.z) << 3;
  };
  const int k = key(rays[0]);
  for (int l = 1; l < m; ++l) {
    if (key(rays[l]) != k) return false;
  }
  return true;
}

// Four rays at a time (lanes past m repeat ray m - 1): five lane masks, the
// direction's three sign bits (std::signbit's) and whether the dominant
// axis is x or y (tri::dominant_axis's rule, as RayPerLane::make computes
// it), a nibble each of `key`; the rays agree when every nibble is 0 or
// 0xf and every group's key is the first's.
bool coherent(const Ray* rays, int m) {
  int first = -1;
  for (int b = 0; b < m; b += 4) {
    __m128 r[4];
    for (int l = 0; l < 4; ++l) r[l] = _mm_loadu_ps(&rays[b + std::min(l, m - 1 - b)].origin.z);  // oz, dx, dy, dz
    _MM_TRANSPOSE4_PS(r[0], r[1], r[2], r[3]);
    const __m128 sign = _mm_set1_ps(-0.0f);
    const __m128 ax = _mm_andnot_ps(sign, r[1]), ay = _mm_andnot_ps(sign, r[2]), az = _mm_andnot_ps(sign, r[3]);
    const __m128 z0 = _mm_and_ps(_mm_cmple_ps(ay, ax), _mm_cmple_ps(az, ax));
    const __m128 z1 = _mm_andnot_ps(z0, _mm_cmple_ps(az, ay));
    const int key = _mm_movemask_ps(r[1]) | _mm_movemask_ps(r[2]) << 4 | _mm_movemask_ps(r[3]) << 8 |
                    _mm_movemask_ps(z0) << 12 | _mm_movemask_ps(z1) << 16;
    if (first < 0) {
      if ((key & 0x11111) * 0xf != key) return false;
      first = key;
    } else if (key != first) {
      return false;
    }
  }
  return true;
}

// Debug builds: the SSE form against the scalar rule.
[[gnu::always_inline]] inline bool coherent_checked(const Ray* rays, int m) {
  const bool c = coherent(rays, m);
  assert(c == coherent_scalar(rays, m));
  return c;
}

}  // namespace

void TriangleInstances::nearest(const Ray& ray, float t_min, float t_max, HitRecord& best) const {
  const BoxRay top(ray);
  const F4 t_min4 = F4::splat(t_min), t_max4 = F4::splat(t_max);
  traverse::nearest1(instance_tree_.nodes.data(), top, t_min, best.t, [&](std::uint32_t code) {
    const std::uint32_t first = code & kFirstMask, count = (code & ~kLeafBit) >> kCountShift;
    for (std::uint32_t k = first; k < first + count; ++k) {
      const MeshInstance& mi = instances_[k];
      const Ray local = local_ray(mi, ray);
      const BoxRay box(local);
      with_fixed_ray(local, [&](const auto& tr) {
      traverse::nearest1(mi.nodes, box, t_min, best.t, [&](std::uint32_t leaf) {
        const std::uint32_t f = leaf & kFirstMask, n = (leaf & ~kLeafBit) >> kCountShift;
        leaf_chunks(mi, f, n, [&](const tri::Vertices<F4>& v, int lanes_in, const std::uint32_t* prims, int stride) {
          const F4 t = tri::triangle_t(tr, v, t_min4, t_max4);
          int mask = movemask(le(t, F4::splat(best.t)) & lt(t, t_max4)) & lanes_in;  // a miss is +inf
          if (mask == 0) return false;
          alignas(16) float ts[4];
          store(ts, t);
          while (mask != 0) {
            const int l = std::countr_zero(static_cast<unsigned>(mask));
            mask &= mask - 1;
            const std::uint32_t prim = prims[l * stride];
            const std::uint32_t object = mi.group ? mi.object + prim : mi.object;
            const std::uint32_t primitive = mi.group ? 0u : prim;
            if (beats(ts[l], object, primitive, best.t, best.object, best.primitive)) {
              best = HitRecord{ts[l], object, primitive, static_cast<std::int32_t>(k), prim};
            }
          }
          return false;
        });
      });
      });
    }
  });
}

bool TriangleInstances::occluded(const Ray& ray, float t_max) const {
  const BoxRay top(ray);
  const F4 zero = F4::zero(), t_max4 = F4::splat(t_max);
  return traverse::any1(instance_tree_.nodes.data(), top, t_max, [&](std::uint32_t code) {
    const std::uint32_t first = code & kFirstMask, count = (code & ~kLeafBit) >> kCountShift;
    for (std::uint32_t k = first; k < first + count; ++k) {
      const MeshInstance& mi = instances_[k];
      const Ray local = local_ray(mi, ray);
      const BoxRay box(local);
      const bool hit = with_fixed_ray(local, [&](const auto& tr) {
        return traverse::any1(mi.nodes, box, t_max, [&](std::uint32_t leaf) {
          const std::uint32_t f = leaf & kFirstMask, n = (leaf & ~kLeafBit) >> kCountShift;
          return leaf_chunks(mi, f, n, [&](const tri::Vertices<F4>& v, int lanes_in, const std::uint32_t*, int) {
            return (movemask(lt(tri::triangle_t(tr, v, zero, t_max4), t_max4)) & lanes_in) != 0;
          });
        });
      });
      if (hit) return true;
    }
    return false;
  });
}

void TriangleInstances::complete_hit(const HitRecord& record, const Ray& ray, Hit& h) const {
  const MeshInstance& mi = instances_[static_cast<std::size_t>(record.instance)];
  const std::uint32_t prim = record.record;
  const float t = record.t;
  h.t = t;
  h.point = ray_at(ray, t);
  h.object = mi.group ? mi.object + prim : mi.object;
  h.primitive = mi.group ? 0u : prim;
  // The triangle's vertex indices: group meshes are 3 prim, 3 prim + 1, ...
  const std::uint32_t group_idx[3] = {3 * prim, 3 * prim + 1, 3 * prim + 2};
  const std::uint32_t* idx = mi.indices == nullptr ? group_idx : mi.indices + 3 * static_cast<std::size_t>(prim);
  const glm::vec3& a = mi.positions[idx[0]];
  const glm::vec3& b = mi.positions[idx[1]];
  const glm::vec3& c = mi.positions[idx[2]];
  // The barycentrics by the traversal's own arithmetic (one lane), the
  // local ray in plain floats (local_ray's arithmetic): a Ray assembled
  // from scalar stores and reloaded in 16-byte pieces stalls on store
  // forwarding, measurably in this once-a-hit function.
  float lo[3], ld[3];
  if (mi.identity) {
    for (int k = 0; k < 3; ++k) {
      lo[k] = ray.origin[k];
      ld[k] = ray.direction[k];
    }
  } else {
    to_object<float>(mi, &ray.origin.x, &ray.direction.x, lo, ld);
  }
  tri::Vertices<F4> v;
  for (int k = 0; k < 3; ++k) {
    v.a[k] = F4::splat(a[k]);
    v.b[k] = F4::splat(b[k]);
    v.c[k] = F4::splat(c[k]);
  }
  F4 b1, b2;
  switch (tri::dominant_axis(ld[0], ld[1], ld[2])) {
    case 0: tri::barycentrics(tri::RayFixed<F4, 0>::broadcast(lo, ld), v, b1, b2); break;
    case 1: tri::barycentrics(tri::RayFixed<F4, 1>::broadcast(lo, ld), v, b1, b2); break;
    default: tri::barycentrics(tri::RayFixed<F4, 2>::broadcast(lo, ld), v, b1, b2); break;
  }
  h.barycentric = glm::vec2(_mm_cvtss_f32(b1.v), _mm_cvtss_f32(b2.v));
  glm::vec3 n = glm::cross(b - a, c - a);
  if (!mi.identity) n = mi.normal_to_world * n;
  n = glm::normalize(n);
  h.inside = glm::dot(ray.direction, n) > 0.0f;
  if (h.inside) n = -n;
  h.normal = n;
  h.shading = n;
  if (mi.normals != nullptr) {
    const float w0 = 1.0f - h.barycentric.x - h.barycentric.y;
    glm::vec3 s = w0 * mi.normals[idx[0]] + h.barycentric.x * mi.normals[idx[1]] + h.barycentric.y * mi.normals[idx[2]];
    if (!mi.identity) s = mi.normal_to_world * s;
    const float len2 = glm::dot(s, s);
    if (len2 > 0.0f && std::isfinite(len2)) {
      s = s / std::sqrt(len2);
      if (h.inside) s = -s;  // the side the geometric normal was turned to
      // A vertex normal may point away from the face it shades (at a
      // silhouette); lighting would then come from behind: keep the face's.
      if (glm::dot(s, n) > 0.0f) h.shading = s;
    }
  }
}

// 16-wide where 9 or more coherent rays fill the packet (`wide16`); else 8
// (or 4) at a time, as without AVX-512.
[[gnu::always_inline]] inline int TriangleInstances::packet_size(const Ray* rays, int left, bool& wide16) const {
  const int m = std::min(16, left);
  wide16 = isa_.avx512() && m > 8 && coherent_checked(rays, m);
  return wide16 ? m : std::min(isa_.avx2() ? 8 : 4, left);
}

void TriangleInstances::nearest_n(const Ray* rays, int n, HitRecord* out) const {
  int i = 0;
  if (packets_) {
    while (n - i >= 2) {
      bool wide16;
      const int m = packet_size(rays + i, n - i, wide16);
      if (wide16 || coherent_checked(rays + i, m)) {
        nearest_packet(rays + i, m, wide16, out + i);
      } else {
        for (int l = 0; l < m; ++l) nearest(rays[i + l], Interval{}.min, Interval{}.max, out[i + l]);
      }
      i += m;
    }
  }
  // A miss's t is +inf = Interval{}.max.
  for (; i < n; ++i) nearest(rays[i], Interval{}.min, Interval{}.max, out[i]);
}

// One packet of m coherent rays (16 wide if `wide16`, else as wide as isa_
// allows up to 8), its best so far out[0, m) replaced where a triangle is nearer.
void TriangleInstances::nearest_packet(const Ray* rays, int m, bool wide16, HitRecord* out) const {
  // The packet's best so far (the analytic objects' hits; a miss is
  // t = +inf, object kNone) in lanes; lanes past m repeat the last ray's.
  alignas(64) float t[16];
  alignas(64) std::int32_t object[16], primitive[16], instance[16], record[16];
  for (int l = 0, lanes = wide16 ? 16 : 8; l < lanes; ++l) {
    const HitRecord& h = out[std::min(l, m - 1)];
    t[l] = h.t;
    object[l] = static_cast<std::int32_t>(h.object);
    primitive[l] = 0;
    instance[l] = -1;
    record[l] = 0;
  }
  if (wide16) {
    lanes::triangles_nearest16(view_, rays, m, t, object, primitive, instance, record);
  } else if (isa_.avx2()) {
    lanes::triangles_nearest8(view_, rays, m, t, object, primitive, instance, record);
  } else {
    const lanes::RayLanes<F4> r = lanes::gather4(rays, m);
    tri::PacketBest<F4> best;
    best.t = F4{_mm_load_ps(t)};
    best.object = F4{_mm_castsi128_ps(_mm_load_si128(reinterpret_cast<const __m128i*>(object)))};
    best.primitive = F4::zero();
    best.instance = F4::index(-1);
    best.record = F4::zero();
    tri::nearest_packet(view_, r, F4::from_mask((1 << m) - 1), best);
    store(t, best.t);
    _mm_store_si128(reinterpret_cast<__m128i*>(object), _mm_castps_si128(best.object.v));
    _mm_store_si128(reinterpret_cast<__m128i*>(primitive), _mm_castps_si128(best.primitive.v));
    _mm_store_si128(reinterpret_cast<__m128i*>(instance), _mm_castps_si128(best.instance.v));
    _mm_store_si128(reinterpret_cast<__m128i*>(record), _mm_castps_si128(best.record.v));
  }
  for (int l = 0; l < m; ++l) {
    if (instance[l] < 0) continue;  // no triangle beat the analytic answer
    out[l] = HitRecord{t[l], static_cast<std::uint32_t>(object[l]), static_cast<std::uint32_t>(primitive[l]),
                       instance[l], static_cast<std::uint32_t>(record[l])};
  }
}

void TriangleInstances::occluded_n(const Ray* rays, const float* t_max, int n, bool* blocked) const {
  int i = 0;
  if (packets_) {
    while (n - i >= 2) {
      bool wide16;
      const int m = packet_size(rays + i, n - i, wide16);
      const int first = i;
      i += m;
      int done = 0;
      for (int l = 0; l < m; ++l) done |= blocked[first + l] ? 1 << l : 0;
      const int all = (1 << m) - 1;
      if (done == all) continue;
      if (!wide16 && !coherent_checked(rays + first, m)) {
        for (int l = 0; l < m; ++l) {
          if (!blocked[first + l]) blocked[first + l] = occluded(rays[first + l], t_max[first + l]);
        }
        continue;
      }
      const int mask = occluded_packet(rays + first, t_max + first, m, wide16, done);
      for (int l = 0; l < m; ++l) blocked[first + l] = ((mask >> l) & 1) != 0;
    }
  }
  for (; i < n; ++i) {
    if (!blocked[i]) blocked[i] = occluded(rays[i], t_max[i]);
  }
}

// One packet of m coherent shadow rays, as nearest_packet: the mask of
// blocked lanes, those in `done` (blocked already) included.
int TriangleInstances::occluded_packet(const Ray* rays, const float* t_max, int m, bool wide16, int done) const {
  if (wide16) return lanes::triangles_occluded16(view_, rays, t_max, m, done);
  if (isa_.avx2()) return lanes::triangles_occluded8(view_, rays, t_max, m, done);
  alignas(16) float limit[4];
  for (int l = 0; l < 4; ++l) limit[l] = t_max[std::min(l, m - 1)];
  return tri::occluded_packet(view_, lanes::gather4(rays, m), F4{_mm_load_ps(limit)}, (1 << m) - 1, done);
}

}  // namespace rt
