#pragma once
// The analytic shapes of a Scene (planes, ellipsoids, boxes) as a World
// traces them: object-space records, and either packets (a small scene: every
// object tested against a packet of rays, one SIMD lane a ray) or a 4-wide
// BVH over the bounded objects with the planes beside it (a large one). The
// nearest-hit and shadow queries of one ray or a batch; every path gives the
// same answers to the bit. Built once, read-only afterwards.

#include <immintrin.h>

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "core/accel/bvh.h"
#include "core/accel/hit_record.h"
#include "core/accel/ray_arrays.h"
#include "core/geometry/hit.h"
#include "core/geometry/interval.h"
#include "core/geometry/ray.h"
#include "core/geometry/shapes.h"
#include "core/scene/scene.h"
#include "core/simd/isa_strategy.h"
#include "core/simd/lanes.h"

namespace rt {

class AnalyticObjects {
 public:
  // The packets-or-tree choice is by the cost of testing every primitive of
  // the scene against a packet (packet_cost), not by an object count: scenes
  // costing at most this take the packet path. Measured on the course scenes
  // (5 and 6 objects, cost 5 and 6) against the tree; 16 ellipsoids is where
  // the tree started to win.
  static constexpr float kPacketMaxCost = 16.0f;
  // Per primitive tested, relative to an ellipsoid; a mesh adds its triangle
  // count (a packet would test them all).
  [[nodiscard]] static float packet_cost(const Scene& scene);

  // `packets`: the packet path (else the tree); `isa`: the widths both run.
  AnalyticObjects(const Scene& scene, bool packets, IsaStrategy isa);

  // The nearest hit with t in `range` (HitRecord::instance -1, `record` a
  // code for complete_hit), or a record that did not hit. Equal t on two
  // objects resolves to the lower object index.
  [[nodiscard]] HitRecord trace(const Ray& ray, Interval range) const;
  // Whether an object lies on the ray with 0 < t < t_max.
  [[nodiscard]] bool occluded(const Ray& ray, float t_max) const;
  // trace(rays[i], Interval{}) into out[i], and occluded(rays[i], t_max[i])
  // into blocked[i], for i < n.
  void trace_n(const Ray* rays, int n, HitRecord* out) const;
  void occluded_n(const Ray* rays, const float* t_max, int n, bool* blocked) const;
  // The same for rays as arrays; the packet path only (packets()).
  void occluded_n(const RayArrays& rays, const float* t_max, int n, bool* blocked) const;
  // trace_n's hits as Hits (complete_hit of each), misses as nullopt: what
  // World::intersect_n answers for a scene without triangles.
  void intersect_n(const Ray* rays, int n, std::optional<Hit>* out) const;
  // The Hit of a hit record's `record` code for `ray` at t, written into `h`
  // field by field (every field). Inline: World::intersect_n builds each
  // Hit in place.
  void complete_hit(std::uint32_t code, const Ray& ray, float t, Hit& h) const;

  // Whether small-scene packets answer the queries (else the tree).
  [[nodiscard]] bool packets() const { return !packet_objects_.empty(); }
  // Rays a packet: 16, 8 or 4 on the packet path, 1 on the tree.
  [[nodiscard]] int packet_width() const { return packets() ? isa_.width() : 1; }
  // Whether the tree's batch queries walk 8 rays at a time (AVX2).
  [[nodiscard]] bool tree_packets() const { return !packet_path_ && isa_.avx2(); }
  // No analytic object at all (a scene of meshes and triangles): the batch
  // queries skip the object walks (their ray gathers, the records' misses).
  [[nodiscard]] bool empty() const { return !packets() && planes_.empty() && bvh_.nodes.empty(); }

 private:
  // What a ray test reads of one object: 64 bytes, one cache line.
  struct alignas(64) Prim {
    glm::mat3 to_local{1.0f};  // world -> object rotation (Q conjugate)
    glm::vec3 position{0.0f};
    glm::vec3 size{1.0f};      // plane: world unit normal; ellipsoid: 1 / radii; box: half sizes
    std::uint32_t tag = 0;     // index into Scene::objects | ShapeType << kShapeShift

    [[nodiscard]] std::uint32_t index() const { return tag & ((1u << kShapeShift) - 1); }
    [[nodiscard]] ShapeType shape() const { return static_cast<ShapeType>(tag >> kShapeShift); }
  };
  static constexpr int kShapeShift = 30;  // SceneLimits::max_objects is far below 2^30

  // Up to four bounded objects of one shape, tested together. 256 bytes.
  struct alignas(64) Block {
    lanes::Block4 lanes;
    ShapeType shape = ShapeType::ellipsoid;
  };
  static constexpr int kLanes = 4;

  // The construction steps, in order (analytic_objects.cpp).
  // The bounded objects' records and padded world boxes, in scene order.
  struct Bounded {
    std::vector<Prim> prims;
    std::vector<Aabb> boxes;
  };
  // Fills planes_ (and, for the packet path, packet_objects_ and ordered_).
  [[nodiscard]] Bounded prepare_records(const Scene& scene);
  // The BVH over the bounded objects, its leaves as singles_ or blocks_.
  void build_tree(const Bounded& bounded);
  // A leaf of several objects as blocks of one shape: returns its new code.
  [[nodiscard]] std::uint32_t add_blocks(const Bounded& bounded, std::uint32_t first, std::uint32_t count);
  // Object `p` into lane `lane` of blocks_.back() (and prims_).
  void set_lane(const Prim& p, int lane);
  // What the AVX2 tree traversal reads (tree_view_ and its arrays).
  void build_tree_view();
  // A Prim as the packet tests read it, with its padded box (empty for planes).
  [[nodiscard]] static lanes::PacketObject packet_object(const Prim& p, const Aabb& box);

  // The queries' steps (analytic_objects_queries.cpp).
  // Nearest t of one plane, or +inf.
  [[nodiscard]] static float plane_t(const Prim& p, const Ray& ray, Interval range);
  // The four lanes' nearest t (+inf for a miss or an unused lane).
  [[nodiscard]] static __m128 hit_t4(const Block& b, const lanes::F4* o, const lanes::F4* d, __m128 t_min,
                                      __m128 t_max);
  // n <= 4 rays against every object (SSE): the nearest t[l] and ordered_
  // index k[l] (< 0: no hit) of lanes l < 4, or the mask of blocked lanes.
  void packet_nearest(const Ray* rays, int n, float* t, std::int32_t* k) const;
  [[nodiscard]] int packet_occluded(const Ray* rays, const float* t_max, int n) const;
  [[nodiscard]] int packet_occluded(const RayArrays& rays, const float* t_max, int n) const;
  static void make_hit(const Prim& p, const Ray& ray, float t, Hit& h);
  // The nearest hits of rays [0, n): on_hit(l, t, code, prim) for ray l
  // meeting an object (code: its HitRecord::record; prim: prim(code)),
  // on_miss(l) for the others. What trace_n writes records with, and
  // intersect_n Hits.
  template <class OnHit, class OnMiss>
  void nearest_n(const Ray* rays, int n, OnHit&& on_hit, OnMiss&& on_miss) const;
  // The packet path's shadow rays, as wide as isa_ allows: from(i) is the
  // rays from i on, as `const Ray*` or RayArrays.
  template <class RaysFrom>
  void packets_occluded_n(RaysFrom from, const float* t_max, int n, bool* blocked) const;
  // The Prim a HitRecord::record code names: on the packet path an index
  // into ordered_, else a tree code (lanes::kKindShift: singles_, prims_ or
  // planes_).
  [[nodiscard]] const Prim& prim(std::uint32_t code) const;
  void prefetch(std::uint32_t code) const;

  IsaStrategy isa_;
  bool packet_path_ = false;  // the packet path was chosen (packets() unless there is no object)
  std::vector<lanes::PacketObject> packet_objects_;  // scene order; empty on the tree path
  std::vector<Prim> ordered_;                        // scene order, what make_hit needs of packet hits
  std::vector<Prim> planes_;                         // tested against every ray, in scene order
  // A BVH leaf is one object, code kLeafBit | index into singles_, or a run
  // of blocks, code kLeafBit | block count << kCountShift | first block.
  Bvh4 bvh_;
  std::vector<Prim> singles_;
  std::vector<Block> blocks_;
  std::vector<Prim> prims_;  // lane l of block b is prims_[b * kLanes + l] (unused lanes are never hit)
  // The tree as the AVX2 traversal reads it (tree_packets() only).
  lanes::TreeView tree_view_;
  std::vector<lanes::PacketObject> plane_objects_;  // planes_ for it
  std::vector<std::uint32_t> plane_index_;          // their scene indices
  std::vector<std::uint8_t> block_used_;            // lanes in use per block
};

// HitRecord::record of an analytic object: kind << lanes::kKindShift |
// index, the tree walks' codes (singles_ 0, prims_ 1, planes_ 2) and
// ordered_ for the packet path's.
namespace analytic_code {
inline constexpr std::uint32_t kKindMask = (1u << lanes::kKindShift) - 1;
inline constexpr std::uint32_t kKindBlock = 1u << lanes::kKindShift;
inline constexpr std::uint32_t kKindPlane = 2u << lanes::kKindShift;
inline constexpr std::uint32_t kKindOrdered = 3u << lanes::kKindShift;
}  // namespace analytic_code

inline const AnalyticObjects::Prim& AnalyticObjects::prim(std::uint32_t code) const {
  const std::size_t index = code & analytic_code::kKindMask;
  switch (code >> lanes::kKindShift) {
    case 0: return singles_[index];
    case 1: return prims_[index];
    case 2: return planes_[index];
    default: return ordered_[index];
  }
}

namespace analytic_detail {
// transpose(m) * v without building the transpose: component i of glm's
// mat3 * vec3 is (t[0][i] v.x + t[1][i] v.y) + t[2][i] v.z, which for
// t = transpose(m) is glm's dot(m[i], v), the same sum in the same order.
[[gnu::always_inline]] inline glm::vec3 transposed_times(const glm::mat3& m, const glm::vec3& v) {
  return {glm::dot(m[0], v), glm::dot(m[1], v), glm::dot(m[2], v)};
}
}  // namespace analytic_detail

// Written into `h` field by field rather than returned: a Hit assembled in a
// temporary and copied into an optional is read back with wide loads of
// narrow stores, which stall store forwarding. Inlined into its callers
// (complete_hit, intersect_n), so the stores of the Hit that emplace()
// default-constructs and this overwrites can be dropped.
[[gnu::always_inline]] inline void AnalyticObjects::make_hit(const Prim& p, const Ray& ray, float t, Hit& h) {
  using analytic_detail::transposed_times;
  // The world normal is transpose(to_local) times the local one: transposing
  // back is exact, the same bits as the rotation to_local came from.
  h.t = t;
  h.point = ray_at(ray, t);
  h.object = p.index();
  h.primitive = 0;  // every analytic shape is one primitive
  h.barycentric = glm::vec2(0.0f);
  glm::vec3 n;
  switch (p.shape()) {
    case ShapeType::plane:
    case ShapeType::triangle:  // never a Prim (core/accel/triangle_instances.h)
    case ShapeType::mesh: n = p.size; break;
    case ShapeType::ellipsoid: {
      const glm::vec3 local = p.to_local * (h.point - p.position);
      n = glm::normalize(transposed_times(p.to_local, shapes::ellipsoid_normal(local, p.size)));
      break;
    }
    case ShapeType::box: {
      const glm::vec3 local = p.to_local * (h.point - p.position);
      n = transposed_times(p.to_local, shapes::box_normal(local, p.size));
      break;
    }
  }
  h.inside = glm::dot(ray.direction, n) > 0.0f;
  if (h.inside) n = -n;
  h.normal = n;
  h.shading = n;
}

[[gnu::always_inline]] inline void AnalyticObjects::complete_hit(std::uint32_t code, const Ray& ray, float t,
                                                                 Hit& h) const {
  make_hit(prim(code), ray, t, h);
}

}  // namespace rt
