// AnalyticObjects, queries: nearest hit and occlusion, for one ray or a
// batch, on the packet path or through the tree.
#include <immintrin.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstddef>
#include <limits>

#include "core/accel/analytic_objects.h"
#include "core/accel/box_ray.h"
#include "core/accel/bvh_traverse.h"

namespace rt {
namespace {

using namespace analytic_code;

// The smallest float above t (t itself for +inf and NaN): the bound that
// lets a later object with exactly the same t through, so ties can go by index.
float next_up(float t) {
  if (t >= 0.0f && t < std::numeric_limits<float>::infinity()) {
    return std::bit_cast<float>(std::bit_cast<std::uint32_t>(t) + 1);
  }
  return std::nextafter(t, std::numeric_limits<float>::infinity());
}

// One ray in every lane, for a block's four objects (hit_t4).
struct Ray4 {
  lanes::F4 o[3], d[3];
};
Ray4 broadcast(const Ray& r) {
  Ray4 out;
  for (int a = 0; a < 3; ++a) {
    out.o[a] = lanes::F4::splat(r.origin[a]);
    out.d[a] = lanes::F4::splat(r.direction[a]);
  }
  return out;
}

// One ray at width 1, for the single-ray tests of one object (F1 lanes).
struct Ray1 {
  lanes::F1 o[3], d[3];

  explicit Ray1(const Ray& r)
      : o{{r.origin.x}, {r.origin.y}, {r.origin.z}}, d{{r.direction.x}, {r.direction.y}, {r.direction.z}} {}
};

// A Prim's numbers as the lane tests read them: to_local's columns are
// m[c * 3 + r] already (glm::mat3 is column-major).
template <class P>
[[gnu::always_inline]] inline lanes::Broadcast<lanes::F1> one(const P& p) {
  static_assert(sizeof(p.to_local) == 9 * sizeof(float));
  return {lanes::ShapeRef{&p.to_local[0][0], &p.position.x, &p.size.x, p.shape()}};
}

// A one-object leaf's test (ellipsoid or box) at width 1.
[[gnu::always_inline]] inline float single_t(const auto& p, const Ray1& r, Interval range) {
  const lanes::F1 lo{range.min}, hi{range.max};
  return (p.shape() == ShapeType::ellipsoid ? lanes::ellipsoid_lanes(one(p), r.o, r.d, lo, hi)
                                            : lanes::box_lanes(one(p), r.o, r.d, lo, hi)).v;
}

// blocked[l] for lanes l < n from a packet test's mask of blocked lanes.
void write_blocked(int mask, int n, bool* blocked) {
  for (int l = 0; l < n; ++l) blocked[l] = ((mask >> l) & 1) != 0;
}

}  // namespace

// Planes are tested in world space: the normal was rotated once at build time.
float AnalyticObjects::plane_t(const Prim& p, const Ray& ray, Interval range) {
  const Ray1 r(ray);
  return lanes::plane_lanes(one(p), r.o, r.d, lanes::F1{range.min}, lanes::F1{range.max}).v;
}

// The block's shape test with each object in its own lane (lanes::BlockLanes).
[[gnu::always_inline]] inline __m128 AnalyticObjects::hit_t4(const Block& b, const lanes::F4* o,
                                                             const lanes::F4* d, __m128 t_min, __m128 t_max) {
  const lanes::BlockLanes objects{b.lanes};
  const lanes::F4 lo{t_min}, hi{t_max};
  return (b.shape == ShapeType::ellipsoid ? lanes::ellipsoid_lanes(objects, o, d, lo, hi)
                                          : lanes::box_lanes(objects, o, d, lo, hi)).v;
}

// Starts loading what `code` names (a node's two cache lines, or a single
// object's one): large scenes do not fit the L2, and a pushed child is
// visited only after its siblings.
inline void AnalyticObjects::prefetch(std::uint32_t code) const {
  if ((code & kLeafBit) == 0) {
    const char* p = reinterpret_cast<const char*>(&bvh_.nodes[code]);
    _mm_prefetch(p, _MM_HINT_T0);
    _mm_prefetch(p + 64, _MM_HINT_T0);
  } else if (((code & ~kLeafBit) >> kCountShift) == 0) {
    _mm_prefetch(reinterpret_cast<const char*>(&singles_[code & kFirstMask]), _MM_HINT_T0);
  }
}

HitRecord AnalyticObjects::trace(const Ray& ray, Interval range) const {
  if (packets() && range.min == Interval{}.min && range.max == Interval{}.max) {
    alignas(16) float t[4];
    alignas(16) std::int32_t k[4];
    packet_nearest(&ray, 1, t, k);
    if (k[0] < 0) return HitRecord{};
    const auto index = static_cast<std::uint32_t>(k[0]);
    return HitRecord{t[0], ordered_[index].index(), 0, -1, kKindOrdered | index};
  }
  // The best hit so far is (best_t, best_index); `limit` = next_up(best_t) is
  // passed to the shapes so that an equal t still comes back and the lower
  // (object, primitive) wins, exactly as a scan in scene order decides (every
  // object here is one primitive, so that is the lower object index). Before
  // any hit, limit = range.max and best_index = 0 reject t == range.max.
  float best_t = range.max, limit = range.max;
  std::uint32_t best_index = 0;
  std::uint32_t best_code = 0;
  bool found = false;
  auto accept = [&](const Prim& p, float t, std::uint32_t code) {
    if (t < best_t || (t == best_t && p.index() < best_index)) {
      best_t = t;
      limit = next_up(t);
      best_index = p.index();
      best_code = code;
      found = true;
    }
  };
  for (std::size_t k = 0; k < planes_.size(); ++k) {
    const Prim& p = planes_[k];
    accept(p, plane_t(p, ray, Interval{range.min, limit}), kKindPlane | static_cast<std::uint32_t>(k));
  }

  if (!bvh_.nodes.empty()) {
    const BoxRay box_ray(ray);
    const Ray1 ray1(ray);
    const Ray4 ray4 = broadcast(ray);
    const __m128 t_min = _mm_set1_ps(range.min);
    // The triangle BVHs' walk with the exact slab test (Slack = false):
    // best_t narrows the rest of it after every leaf.
    traverse::nearest1<false>(
        bvh_.nodes.data(), box_ray, range.min, best_t,
        [&](std::uint32_t code) {
          const std::uint32_t first = code & kFirstMask, count = (code & ~kLeafBit) >> kCountShift;
          if (count == 0) {
            const Prim& p = singles_[first];
            accept(p, single_t(p, ray1, Interval{range.min, limit}), first);
          }
          for (std::uint32_t k = first; k < first + count; ++k) {
            const __m128 limit4 = _mm_set1_ps(limit);
            const __m128 t4 = hit_t4(blocks_[k], ray4.o, ray4.d, t_min, limit4);
            int mask = _mm_movemask_ps(_mm_cmplt_ps(t4, limit4));
            if (mask == 0) continue;
            alignas(16) float t[4];
            _mm_store_ps(t, t4);
            while (mask != 0) {
              const int l = std::countr_zero(static_cast<unsigned>(mask));
              mask &= mask - 1;
              const std::uint32_t slot = k * kLanes + static_cast<std::uint32_t>(l);
              accept(prims_[slot], t[l], kKindBlock | slot);
            }
          }
        },
        [this](const Bvh4Node*, std::uint32_t code) { prefetch(code); });
  }

  if (!found) return HitRecord{};
  return HitRecord{best_t, best_index, 0, -1, best_code};
}

// The widest packets build their Hits in the lanes (make_hit's bits).
void AnalyticObjects::intersect_n(const Ray* rays, int n, std::optional<Hit>* out) const {
  if (isa_.avx512() && packets()) {
    for (; n > 8; rays += 16, out += 16, n -= 16) {
      lanes::nearest16_hits(packet_objects_.data(), packet_objects_.size(), rays, std::min(16, n), out);
    }
    if (n <= 0) return;
  }
  nearest_n(
      rays, n,
      [&](int l, float t, std::uint32_t, const Prim& p) __attribute__((always_inline)) {
        make_hit(p, rays[l], t, out[l].emplace());
      },
      [&](int l) __attribute__((always_inline)) { out[l] = std::nullopt; });
}

void AnalyticObjects::packet_nearest(const Ray* rays, int n, float* t, std::int32_t* k) const {
  const lanes::RayLanes<lanes::F4> r = lanes::gather4(rays, n);
  lanes::F4 best_t, best_k;
  lanes::nearest(packet_objects_.data(), packet_objects_.size(), r, best_t, best_k);
  _mm_store_ps(t, best_t.v);
  _mm_store_si128(reinterpret_cast<__m128i*>(k), _mm_castps_si128(best_k.v));
}

int AnalyticObjects::packet_occluded(const Ray* rays, const float* t_max, int n) const {
  const lanes::RayLanes<lanes::F4> r = lanes::gather4(rays, n);
  alignas(16) float limit[4];
  for (int l = 0; l < 4; ++l) limit[l] = t_max[l < n ? l : 0];
  return lanes::occluded(packet_objects_.data(), packet_objects_.size(), r, lanes::F4{_mm_load_ps(limit)},
                         (1 << n) - 1);
}

int AnalyticObjects::packet_occluded(const RayArrays& rays, const float* t_max, int n) const {
  const lanes::RayLanes<lanes::F4> r = lanes::load4(rays, n);
  alignas(16) float limit[4];
  for (int l = 0; l < 4; ++l) limit[l] = t_max[l < n ? l : 0];
  return lanes::occluded(packet_objects_.data(), packet_objects_.size(), r, lanes::F4{_mm_load_ps(limit)},
                         (1 << n) - 1);
}

// With 8-wide packets, a tail of up to 4 rays goes to the SSE packet (small
// scenes) or ray by ray (the tree: a packet of fewer rays than that costs
// more than their single traversals).
template <class OnHit, class OnMiss>
[[gnu::always_inline]] inline void AnalyticObjects::nearest_n(const Ray* rays, int n, OnHit&& on_hit,
                                                              OnMiss&& on_miss) const {
  alignas(64) float t[16];
  alignas(64) std::int32_t k[16];
  // Lanes [0, m) of a packet test's t and k (< 0: no hit; else kind | k is
  // the record code, prim_of(k) its Prim) for rays base + l.
  auto emit = [&](int base, int m, std::uint32_t kind, auto&& prim_of) __attribute__((always_inline)) {
    for (int l = 0; l < m; ++l) {
      if (k[l] < 0) {
        on_miss(base + l);
      } else {
        const auto index = static_cast<std::uint32_t>(k[l]);
        on_hit(base + l, t[l], kind | index, prim_of(index));
      }
    }
  };
  int i = 0;
  if (empty()) {
    for (; i < n; ++i) on_miss(i);
    return;
  }
  if (!packets()) {
    if (isa_.avx2()) {  // tree_packets(): not empty() and not packets()
      auto prim_of = [&](std::uint32_t code) -> const Prim& {  // prim() of a tree code
        const std::size_t index = code & kKindMask;
        const std::uint32_t kind = code >> lanes::kKindShift;
        return kind == 0 ? singles_[index] : kind == 1 ? prims_[index] : planes_[index];
      };
      for (; n - i >= 4; i += 8) {
        const int m = std::min(8, n - i);
        lanes::tree_nearest8(tree_view_, rays + i, m, t, k);  // k: the tree codes
        emit(i, m, 0u, prim_of);
      }
    }
    for (; i < n; ++i) {
      const HitRecord r = trace(rays[i], Interval{});
      if (r.hit()) {
        on_hit(i, r.t, r.record, prim(r.record));
      } else {
        on_miss(i);
      }
    }
    return;
  }
  auto ordered = [&](std::uint32_t index) -> const Prim& { return ordered_[index]; };
  // The widest packets while more than the next width's rays are left.
  if (isa_.avx512()) {
    for (; n - i > 8; i += 16) {
      const int m = std::min(16, n - i);
      lanes::nearest16(packet_objects_.data(), packet_objects_.size(), rays + i, m, t, k);
      emit(i, m, kKindOrdered, ordered);
    }
  }
  if (isa_.avx2()) {
    for (; n - i > 4; i += 8) {
      const int m = std::min(8, n - i);
      lanes::nearest8(packet_objects_.data(), packet_objects_.size(), rays + i, m, t, k);
      emit(i, m, kKindOrdered, ordered);
    }
  }
  for (; i < n; i += 4) {
    const int m = std::min(4, n - i);
    packet_nearest(rays + i, m, t, k);
    emit(i, m, kKindOrdered, ordered);
  }
}

void AnalyticObjects::trace_n(const Ray* rays, int n, HitRecord* out) const {
  nearest_n(
      rays, n,
      [&](int l, float t, std::uint32_t code, const Prim& p) __attribute__((always_inline)) {
        out[l] = HitRecord{t, p.index(), 0, -1, code};
      },
      [&](int l) __attribute__((always_inline)) { out[l] = HitRecord{}; });
}

void AnalyticObjects::occluded_n(const Ray* rays, const float* t_max, int n, bool* blocked) const {
  int i = 0;
  if (empty()) {
    std::fill(blocked, blocked + n, false);
    return;
  }
  if (!packets()) {
    if (isa_.avx2()) {  // tree_packets(), as in nearest_n
      for (; n - i >= 4; i += 8) {
        const int m = std::min(8, n - i);
        write_blocked(lanes::tree_occluded8(tree_view_, rays + i, t_max + i, m), m, blocked + i);
      }
    }
    for (; i < n; ++i) blocked[i] = occluded(rays[i], t_max[i]);
    return;
  }
  packets_occluded_n([rays](int first) { return rays + first; }, t_max, n, blocked);
}

// While more than the next width's rays are left: 16, 8, then 4 rays a
// packet (each packet test takes `const Ray*` or RayArrays).
template <class RaysFrom>
void AnalyticObjects::packets_occluded_n(RaysFrom from, const float* t_max, int n, bool* blocked) const {
  int i = 0;
  if (isa_.avx512()) {
    for (; n - i > 8; i += 16) {
      const int m = std::min(16, n - i);
      write_blocked(lanes::occluded16(packet_objects_.data(), packet_objects_.size(), from(i), t_max + i, m), m,
                    blocked + i);
    }
  }
  if (isa_.avx2()) {
    for (; n - i > 4; i += 8) {
      const int m = std::min(8, n - i);
      write_blocked(lanes::occluded8(packet_objects_.data(), packet_objects_.size(), from(i), t_max + i, m), m,
                    blocked + i);
    }
  }
  for (; i < n; i += 4) {
    const int m = std::min(4, n - i);
    write_blocked(packet_occluded(from(i), t_max + i, m), m, blocked + i);
  }
}

void AnalyticObjects::occluded_n(const RayArrays& rays, const float* t_max, int n, bool* blocked) const {
  packets_occluded_n([&rays](int first) { return rays.from(first); }, t_max, n, blocked);
}

bool AnalyticObjects::occluded(const Ray& ray, float t_max) const {
  if (packets()) return packet_occluded(&ray, &t_max, 1) != 0;
  const Interval range{0.0f, t_max};
  // Planes first: they are cheap, and the ground blocks many shadow rays.
  for (const Prim& p : planes_) {
    if (plane_t(p, ray, range) < t_max) return true;
  }
  if (bvh_.nodes.empty()) return false;

  const BoxRay box_ray(ray);
  const Ray1 ray1(ray);
  const Ray4 ray4 = broadcast(ray);
  const __m128 t_min = _mm_set1_ps(0.0f), t_max4 = _mm_set1_ps(t_max);
  return traverse::any1<false>(
      bvh_.nodes.data(), box_ray, t_max,
      [&](std::uint32_t code) {
        const std::uint32_t first = code & kFirstMask, count = (code & ~kLeafBit) >> kCountShift;
        if (count == 0 && single_t(singles_[first], ray1, range) < t_max) return true;
        for (std::uint32_t k = first; k < first + count; ++k) {
          if (_mm_movemask_ps(_mm_cmplt_ps(hit_t4(blocks_[k], ray4.o, ray4.d, t_min, t_max4), t_max4)) != 0) {
            return true;
          }
        }
        return false;
      },
      [this](const Bvh4Node*, std::uint32_t code) { prefetch(code); });
}

}  // namespace rt
