#pragma once
// The render-ready form of a Scene: object-space transforms precomputed;
// a small scene's objects as packet records (core/simd/lanes.h), a large one's
// bounded objects in a 4-wide BVH (unbounded planes beside it); the
// nearest-hit and shadow queries for one ray or a batch. Every path gives
// the same answers to the bit. Built once per render, read-only and shared
// by all render threads afterwards.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "core/accel/bvh.h"
#include "core/geometry/hit.h"
#include "core/geometry/interval.h"
#include "core/simd/lanes.h"
#include "core/accel/mesh_instance.h"
#include "core/geometry/ray.h"
#include "core/accel/ray_arrays.h"
#include "core/scene/scene.h"
#include "core/geometry/shapes.h"
#include "core/lights/light_set.h"

namespace rt {

// What a nearest-hit query finds before the shading Hit is built: the
// ray's t and which object and primitive, as Embree's rtcIntersect returns
// them (World::trace_n), plus what World::complete_hit needs to build the
// Hit (normal, point, barycentrics) from it. 20 bytes.
struct HitRecord {
  static constexpr std::uint32_t kNone = 0xffffffffu;  // `object` when nothing was hit
  float t = __builtin_inff();        // +inf when nothing was hit
  std::uint32_t object = kNone;      // index into Scene::objects
  std::uint32_t primitive = 0;       // as Hit::primitive
  // The World's triangle instance hit (>= 0), or -1: an analytic object (or nothing).
  std::int32_t instance = -1;
  // The instance's triangle (its mesh index), or the analytic object's
  // record in the World (an internal code, meaningful only to complete_hit).
  std::uint32_t record = 0;

  [[nodiscard]] bool hit() const { return object != kNone; }
};

class World {
 public:
  // How queries run: `best` traces a small scene in packets as wide as the
  // CPU allows (16 rays with AVX-512, 8 with AVX2, else 4) and a
  // large one through the tree; `packets8` keeps packets to AVX2's 8 and
  // `packets4` to SSE's 4; `tree` sends every ray through the tree (what
  // tests compare the packet paths with).
  enum class Mode : std::uint8_t { best, packets4, tree, packets8 };
  // `layout`: how the triangle BVHs' leaves hold their triangles (a knob
  // for tests and benchmarks; see TriangleBvh::Layout).
  explicit World(const Scene& scene, Mode mode = Mode::best,
                 TriangleBvh::Layout layout = TriangleBvh::Layout::automatic);

  // The nearest hit with t in `range`, its normal facing the ray. Equal t on
  // two objects resolves to the lower object index, as a scan in scene order
  // would.
  [[nodiscard]] std::optional<Hit> intersect(const Ray& ray, Interval range = {}) const;
  // Whether anything lies on the ray with 0 < t < t_max (a shadow query: no normal, any hit).
  [[nodiscard]] bool occluded(const Ray& ray, float t_max) const;

  // intersect(rays[i]) into out[i] for i < n, and occluded(rays[i], t_max[i])
  // into blocked[i]. A small scene is tested a packet of rays at a time
  // against every object (one SIMD lane a ray, each object's box first),
  // which beats the tree when there is little to cull; a large one's rays go
  // through the tree 8 at a time with AVX2, else one by one.
  void intersect_n(const Ray* rays, int n, std::optional<Hit>* out) const;
  void occluded_n(const Ray* rays, const float* t_max, int n, bool* blocked) const;
  // occluded_n of rays given as arrays: the same answers. The small scenes'
  // packets load them straight into lanes; every other world copies them
  // into Rays, 64 at a time, for occluded_n.
  void occluded_n(const RayArrays& rays, const float* t_max, int n, bool* blocked) const;
  // The lean form of intersect_n: out[i] is what intersect(rays[i]) would
  // find (the same t, object and primitive to the bit), without building
  // the shading Hit; intersect_n is trace_n then complete_hit of each hit.
  void trace_n(const Ray* rays, int n, HitRecord* out) const;
  // The Hit of a record that hit (record.hit()) of trace_n or
  // intersect's ray `ray`: the same bits intersect(ray) returns. Written
  // into `h` field by field (every field), e.g. into an optional's emplace().
  void complete_hit(const HitRecord& record, const Ray& ray, Hit& h) const;
  // Rays per packet: 16, 8 or 4 on the packet path (a single ray is a
  // packet of one), 1 when every query goes through the tree.
  [[nodiscard]] int packet_width() const { return packet_objects_.empty() ? 1 : wide16_ ? 16 : wide_ ? 8 : 4; }
  [[nodiscard]] bool packets() const { return !packet_objects_.empty(); }
  // Whether the *_n queries of a large scene send 8 rays at a time through
  // the tree (AVX2) rather than one by one.
  [[nodiscard]] bool tree_packets() const { return tree_wide_; }
  // Rays per packet of the *_n queries' triangle walks: 16 (AVX-512), 8
  // (AVX2), 4, or 1 when every query goes through the tree.
  [[nodiscard]] int triangle_packet_width() const {
    return !triangle_packets_ ? 1 : triangle_wide16_ ? 16 : triangle_wide_ ? 8 : 4;
  }

  // Bytes of what the World built for triangles (BVH nodes, leaf triangle
  // records, the world-space meshes of triangle objects, the instances and
  // their tree), not counting the Scene's own meshes: rt-bench's bytes= of
  // ours-build. 0 for a scene without triangles.
  [[nodiscard]] std::size_t triangle_bytes() const { return triangle_bytes_; }
  // Placed meshes (a run of consecutive triangle objects counts as one).
  [[nodiscard]] std::size_t mesh_instances() const { return instances_.size(); }

  [[nodiscard]] const Scene& scene() const { return scene_; }
  // The scene's lights with unit directions.
  [[nodiscard]] const std::vector<Light>& lights() const { return lights_; }
  // Every light of the scene behind the light seam (core/lights/light_set.h),
  // built once with the World and shared by every render thread.
  [[nodiscard]] const LightSet& light_set() const { return *light_set_; }

 private:
  // What a ray test reads of one object: 64 bytes, one cache line.
  struct alignas(64) Prim {
    glm::mat3 to_local{1.0f};  // world -> object rotation (Q conjugate)
    glm::vec3 position{0.0f};
    glm::vec3 size{1.0f};      // plane: world unit normal; ellipsoid: 1 / radii; box: half sizes
    std::uint32_t tag = 0;     // index into scene_.objects | ShapeType << kShapeShift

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

  // The packets-or-tree choice is by the cost of testing every primitive of
  // the scene against a packet (packet_cost), not by an object count: scenes
  // costing at most this take the packet path. Measured on the course scenes
  // (5 and 6 objects, cost 5 and 6) against the tree; 16 ellipsoids is where
  // the tree started to win.
  static constexpr float kPacketMaxCost = 16.0f;
  [[nodiscard]] static float packet_cost(const Scene& scene);

  // The construction steps, in order (world_records.cpp, world_tree.cpp).
  // The bounded objects' records and padded world boxes, in scene order.
  struct Bounded {
    std::vector<Prim> prims;
    std::vector<Aabb> boxes;
  };
  // Fills planes_ (and, for the packet path, packet_objects_ and ordered_).
  [[nodiscard]] Bounded prepare_records(bool packets);
  // The BVH over the bounded objects, its leaves as singles_ or blocks_.
  void build_tree(const Bounded& bounded);
  // What the AVX2 tree traversal reads (tree_view_ and its arrays).
  void build_tree_view();

  // Nearest t of one plane, or +inf (bounded objects: bounded_t and hit_t4 in world.cpp).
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
  // The analytic objects' nearest hits of rays [0, n): on_hit(l, t, code,
  // prim) for ray l meeting one (code: its HitRecord::record; prim:
  // analytic_prim(code)), on_miss(l) for the others. What trace_objects_n
  // writes records with, and intersect_n of a scene without triangles Hits.
  template <class OnHit, class OnMiss>
  void objects_n(const Ray* rays, int n, OnHit&& on_hit, OnMiss&& on_miss) const;
  // The Prim an analytic HitRecord::record names: on the packet path an
  // index into ordered_, else a tree code (lanes::kKindShift: singles_,
  // prims_ or planes_).
  [[nodiscard]] const Prim& analytic_prim(std::uint32_t code) const;
  // A Prim as the packet tests read it, with its padded box (empty for planes).
  [[nodiscard]] static lanes::PacketObject packet_object(const Prim& p, const Aabb& box);
  void prefetch(std::uint32_t code) const;

  // The analytic objects' queries (world_queries.cpp); the public ones add
  // the triangles' (world_triangles.cpp).
  [[nodiscard]] HitRecord trace_objects(const Ray& ray, Interval range) const;
  [[nodiscard]] bool occluded_objects(const Ray& ray, float t_max) const;
  void trace_objects_n(const Ray* rays, int n, HitRecord* out) const;
  // No analytic object at all (a scene of meshes and triangles): the batch
  // queries skip the object walks (their ray gathers, the records' misses).
  [[nodiscard]] bool no_objects() const { return !packets() && planes_.empty() && bvh_.nodes.empty(); }
  void occluded_objects_n(const Ray* rays, const float* t_max, int n, bool* blocked) const;
  template <class RaysFrom>
  void packets_occluded_n(RaysFrom from, const float* t_max, int n, bool* blocked) const;

  // Triangles (world_meshes.cpp builds, world_triangles.cpp queries).
  // `best` is the best hit so far of one ray (an analytic object's, or none
  // with best.t the range's end), replaced by a nearer triangle's.
  void prepare_triangles(TriangleBvh::Layout layout);
  void triangles_nearest(const Ray& ray, float t_min, float t_max, HitRecord& best) const;
  [[nodiscard]] bool triangles_occluded(const Ray& ray, float t_max) const;
  // `best` (the analytic objects' answer) replaced by a nearer triangle's.
  void nearest_single(const Ray& ray, HitRecord& best) const;
  void make_triangle_hit(const MeshInstance& mi, std::uint32_t prim, const Ray& ray, float t, Hit& h) const;

  const Scene& scene_;
  std::vector<lanes::PacketObject> packet_objects_;  // scene order; empty on the tree path
  bool wide_ = false;                                // packets of 8 (AVX2)
  bool wide16_ = false;                              // ... of 16 (AVX-512) where more than 8 rays are left
  bool tree_wide_ = false;                           // tree traversal 8 rays at a time (AVX2)
  lanes::TreeView tree_view_;                        // what that traversal reads
  std::vector<lanes::PacketObject> plane_objects_;   // planes_ for it
  std::vector<std::uint32_t> plane_index_;           // their scene indices
  std::vector<std::uint8_t> block_used_;             // lanes in use per block
  std::vector<Prim> ordered_;              // scene order, what make_hit needs of packet hits
  std::vector<Prim> planes_;         // tested against every ray, in scene order
  // A BVH leaf is one object, code kLeafBit | index into singles_, or a run
  // of blocks, code kLeafBit | block count << kCountShift | first block.
  Bvh4 bvh_;
  std::vector<Prim> singles_;
  std::vector<Block> blocks_;
  std::vector<Prim> prims_;  // lane l of block b is prims_[b * kLanes + l] (unused lanes are never hit)
  std::vector<Light> lights_;
  std::unique_ptr<const LightSet> light_set_;  // built from lights_, last

  std::vector<std::unique_ptr<Mesh>> group_meshes_;          // triangle objects, world space
  std::vector<std::unique_ptr<TriangleBvh>> triangle_bvhs_;  // one per group and per Scene mesh used
  std::vector<MeshInstance> instances_;                      // in instance_tree_'s leaf order
  Bvh4 instance_tree_;                                       // over the instances' padded world boxes
  TriangleView triangle_view_;
  bool triangle_packets_ = false;  // *_n trace triangles in packets
  bool triangle_wide_ = false;     // ... of 8 (AVX2), else 4
  bool triangle_wide16_ = false;   // ... of 16 (AVX-512) where 9 or more rays are coherent
  std::size_t triangle_bytes_ = 0;
};

}  // namespace rt
