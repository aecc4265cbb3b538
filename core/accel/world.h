#pragma once
// The render-ready form of a Scene, in parts with one job each (as pbrt-v4
// separates shapes, primitives and aggregates):
//   AnalyticObjects    the planes, ellipsoids and boxes: object-space
//                      records, as packets (a small scene) or in a 4-wide
//                      BVH with the planes beside it (a large one);
//   TriangleInstances  the meshes and triangle runs placed as instances,
//                      each with its BVH, under a top-level tree;
//   IsaStrategy        which instruction set the packets run on (SSE, AVX2,
//                      AVX-512), chosen once here;
// and World, which owns them and answers the nearest-hit and shadow
// queries for one ray or a batch by asking each part and keeping the nearer
// (the analytic objects first, then the triangles bounded by their hit).
// Every path gives the same answers to the bit. Built once per render,
// read-only and shared by all render threads afterwards.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <optional>
#include <vector>

#include "core/accel/analytic_objects.h"
#include "core/accel/bvh.h"
#include "core/accel/hit_record.h"
#include "core/accel/mesh_instance.h"
#include "core/accel/ray_arrays.h"
#include "core/accel/triangle_bvh.h"
#include "core/accel/triangle_instances.h"
#include "core/geometry/hit.h"
#include "core/geometry/interval.h"
#include "core/geometry/ray.h"
#include "core/geometry/shapes.h"
#include "core/lights/light_set.h"
#include "core/scene/scene.h"
#include "core/simd/isa_strategy.h"
#include "core/simd/lanes.h"

namespace rt {

class World {
 public:
  // How queries run: `best` traces a small scene in packets as wide as the
  // CPU allows (16 rays with AVX-512, 8 with AVX2, else 4) and a
  // large one through the tree; `packets8` keeps packets to AVX2's 8 and
  // `packets4` to SSE's 4; `tree` sends every ray through the tree (what
  // tests compare the packet paths with).
  enum class Mode : std::uint8_t { best, packets4, tree, packets8 };
  // `layout`: how the triangle BVHs' leaves hold their triangles (a knob
  // for tests and benchmarks; see TriangleBvh::Layout). `build_threads`:
  // how many threads the BVH builds may use, as RenderOptions::threads
  // (0: every hardware thread); the World is the same for any count.
  explicit World(const Scene& scene, Mode mode = Mode::best,
                 TriangleBvh::Layout layout = TriangleBvh::Layout::automatic, int build_threads = 0);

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
  [[nodiscard]] int packet_width() const { return objects_.packet_width(); }
  [[nodiscard]] bool packets() const { return objects_.packets(); }
  // Whether the *_n queries of a large scene send 8 rays at a time through
  // the tree (AVX2) rather than one by one.
  [[nodiscard]] bool tree_packets() const { return objects_.tree_packets(); }
  // Rays per packet of the *_n queries' triangle walks: 16 (AVX-512), 8
  // (AVX2), 4, or 1 when every query goes through the tree.
  [[nodiscard]] int triangle_packet_width() const { return triangles_.packet_width(); }

  // Bytes of what the World built for triangles (TriangleInstances::bytes):
  // rt-bench's bytes= of ours-build. 0 for a scene without triangles.
  [[nodiscard]] std::size_t triangle_bytes() const { return triangles_.bytes(); }
  // Placed meshes (a run of consecutive triangle objects counts as one).
  [[nodiscard]] std::size_t mesh_instances() const { return triangles_.size(); }

  [[nodiscard]] const Scene& scene() const { return scene_; }
  // The scene's lights with unit directions.
  [[nodiscard]] const std::vector<Light>& lights() const { return light_set_->punctual(); }
  // Every light of the scene behind the light seam (core/lights/light_set.h),
  // built once with the World and shared by every render thread.
  [[nodiscard]] const LightSet& light_set() const { return *light_set_; }

 private:
  // The parts' construction arguments from the Mode (world.cpp).
  [[nodiscard]] static IsaStrategy isa_for(Mode mode);
  [[nodiscard]] static unsigned resolve_threads(int build_threads);

  const Scene& scene_;
  IsaStrategy isa_;                // chosen once; the parts keep copies
  AnalyticObjects objects_;        // the analytic shapes
  TriangleInstances triangles_;    // the meshes and triangle runs
  std::unique_ptr<const LightSet> light_set_;  // the scene's lights, directions normalised
};

}  // namespace rt
