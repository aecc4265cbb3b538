#pragma once
// The render-ready form of a Scene: object-space transforms precomputed, the
// bounded objects in a 4-wide BVH (unbounded planes beside it), the
// nearest-hit query and the shadow query. Built once per render, read-only
// and shared by all render threads afterwards.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "core/bvh.h"
#include "core/hit.h"
#include "core/interval.h"
#include "core/ray.h"
#include "core/scene.h"
#include "core/shapes.h"

namespace rt {

class World {
 public:
  // `packets`: let a small scene take the packet path (false: the tree for
  // every query, what tests compare the packet path with).
  explicit World(const Scene& scene, bool packets = true);

  // The nearest hit with t in `range`, its normal facing the ray. Equal t on
  // two objects resolves to the lower object index, as a scan in scene order
  // would.
  [[nodiscard]] std::optional<Hit> intersect(const Ray& ray, Interval range = {}) const;
  // Whether anything lies on the ray with 0 < t < t_max (a shadow query: no normal, any hit).
  [[nodiscard]] bool occluded(const Ray& ray, float t_max) const;

  // intersect(rays[i]) into out[i] for i < n, and occluded(rays[i], t_max[i])
  // into blocked[i]. A small scene is tested four rays at a time against
  // every object (one SSE lane a ray, each object's box first), which beats
  // the tree when there is little to cull; a large one goes ray by ray.
  void intersect_n(const Ray* rays, int n, std::optional<Hit>* out) const;
  void occluded_n(const Ray* rays, const float* t_max, int n, bool* blocked) const;
  // Whether queries take the packet path (a single ray is a packet of one):
  // the scene is small and the World was built with packets allowed.
  [[nodiscard]] bool packets() const { return !packet_objects_.empty(); }

  [[nodiscard]] const Scene& scene() const { return scene_; }
  // The scene's lights with unit directions.
  [[nodiscard]] const std::vector<Light>& lights() const { return lights_; }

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
    shapes::Lanes4 lanes;
    ShapeType shape = ShapeType::ellipsoid;
  };
  static constexpr int kLanes = 4;

  // One object of a small scene in every lane, for the packet queries.
  struct alignas(64) Broadcast {
    shapes::Lanes4 lanes;  // planes: position and the unit normal in size
    __m128 lo[3], hi[3];   // the padded world box (object_box), unused for planes
    ShapeType shape = ShapeType::ellipsoid;
  };
  // Up to four rays, SoA, with their clamped reciprocal directions.
  struct Packet {
    shapes::Ray4 ray;
    __m128 inv[3];
  };
  // Scenes with at most this many objects take the packet path: measured on
  // the course scenes (5 and 6 objects) against the tree.
  static constexpr std::size_t kPacketMaxObjects = 16;

  // Nearest t of one plane, or +inf (bounded objects: bounded_t and hit_t4 in world.cpp).
  [[nodiscard]] static float plane_t(const Prim& p, const Ray& ray, Interval range);
  // The four lanes' nearest t (+inf for a miss or an unused lane).
  [[nodiscard]] static __m128 hit_t4(const Block& b, const shapes::Ray4& ray, __m128 t_min, __m128 t_max);
  [[nodiscard]] static Packet gather(const Ray* rays, int n);
  [[nodiscard]] static __m128 box_mask(const Broadcast& b, const Packet& p, __m128 t_min, __m128 t_max);
  // n <= 4 rays against every object: nearest hits into out[0..n), or the
  // mask of blocked lanes.
  void packet_nearest(const Ray* rays, int n, std::optional<Hit>* out) const;
  [[nodiscard]] int packet_occluded(const Ray* rays, const float* t_max, int n) const;
  // Four rays' nearest t against one broadcast object.
  [[nodiscard]] static __m128 packet_t4(const Broadcast& b, const shapes::Ray4& ray, __m128 t_min, __m128 t_max);
  [[nodiscard]] static Hit make_hit(const Prim& p, const Ray& ray, float t);
  void prefetch(std::uint32_t code) const;

  const Scene& scene_;
  std::vector<Broadcast> packet_objects_;  // scene order; empty for a large scene
  std::vector<Prim> ordered_;              // scene order, what make_hit needs of packet hits
  std::vector<Prim> planes_;         // tested against every ray, in scene order
  // A BVH leaf is one object, code kLeafBit | index into singles_, or a run
  // of blocks, code kLeafBit | block count << kCountShift | first block.
  Bvh4 bvh_;
  std::vector<Prim> singles_;
  std::vector<Block> blocks_;
  std::vector<Prim> prims_;  // lane l of block b is prims_[b * kLanes + l] (unused lanes are never hit)
  std::vector<Light> lights_;
};

}  // namespace rt
