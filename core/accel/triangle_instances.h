#pragma once
// The triangles of a Scene as a World traces them: runs of consecutive
// triangle objects become world-space meshes; each Scene mesh gets one BVH
// (core/accel/triangle_bvh.h) however many objects place it, and each
// placement is an instance (core/accel/mesh_instance.h: rays are taken into
// its object space); the instances get a top-level 4-wide tree of their
// world boxes. The nearest-hit and shadow queries of one ray or a batch
// (single rays with four triangles in SSE lanes; packets of 4, 8 or 16
// coherent rays). Built once, read-only afterwards.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include <glm/mat3x3.hpp>

#include "core/accel/bvh.h"
#include "core/accel/hit_record.h"
#include "core/accel/mesh_instance.h"
#include "core/accel/triangle_bvh.h"
#include "core/geometry/hit.h"
#include "core/geometry/ray.h"
#include "core/scene/scene.h"
#include "core/simd/isa_strategy.h"

namespace rt {

class TriangleInstances {
 public:
  // `packets`: the batch queries trace packets of coherent rays, as wide as
  // `isa` allows (else ray by ray); `threads` (>= 1): how many threads the
  // BVH builds may use (the BVHs are the same for any count).
  TriangleInstances(const Scene& scene, TriangleBvh::Layout layout, unsigned threads, bool packets,
                    IsaStrategy isa);

  // `best` is the best hit so far of one ray (an analytic object's, or none
  // with best.t the range's end), replaced by a nearer triangle's with t in
  // [t_min, t_max). Ties go to the lower (object, primitive).
  void nearest(const Ray& ray, float t_min, float t_max, HitRecord& best) const;
  // Whether a triangle lies on the ray with 0 < t < t_max.
  [[nodiscard]] bool occluded(const Ray& ray, float t_max) const;
  // nearest(rays[i], Interval{}) into the best-so-far out[i], and
  // occluded(rays[i], t_max[i]) into blocked[i] where it is not true
  // already, for i < n.
  void nearest_n(const Ray* rays, int n, HitRecord* out) const;
  void occluded_n(const Ray* rays, const float* t_max, int n, bool* blocked) const;
  // The Hit of a triangle's record (record.instance >= 0) for `ray`, into
  // `h` field by field (every field).
  void complete_hit(const HitRecord& record, const Ray& ray, Hit& h) const;

  [[nodiscard]] bool empty() const { return instances_.empty(); }
  // Placed meshes (a run of consecutive triangle objects counts as one).
  [[nodiscard]] std::size_t size() const { return instances_.size(); }
  // Rays per packet of the batch queries: 16, 8, 4, or 1 (ray by ray).
  [[nodiscard]] int packet_width() const { return packets_ ? isa_.width() : 1; }
  // Bytes of what was built (BVH nodes, leaf triangle records, the
  // world-space meshes of triangle objects, the instances and their tree),
  // not counting the Scene's own meshes. 0 for a scene without triangles.
  [[nodiscard]] std::size_t bytes() const { return bytes_; }

 private:
  // The construction steps, in order (triangle_instances.cpp). One BVH to
  // build: of a world-space mesh of a triangle run, or of a Scene mesh.
  struct Job {
    const Mesh* mesh;
    std::unique_ptr<TriangleBvh> bvh;
  };
  // Which job each triangle run (by its first object) and each Scene mesh
  // placed by an object builds; SIZE_MAX: none.
  struct Jobs {
    std::vector<Job> list;
    std::vector<std::size_t> run_job;   // per object: the job of the run it starts
    std::vector<std::size_t> mesh_job;  // per Scene mesh
  };
  // The world-space meshes of triangle runs (into group_meshes_) and the jobs.
  [[nodiscard]] Jobs plan_jobs(const Scene& scene);
  // The run of triangle objects [first, end) as one world-space mesh.
  [[nodiscard]] std::unique_ptr<Mesh> group_mesh(const std::vector<Object>& objects, std::size_t first,
                                                 std::size_t end);
  // Every job's BVH, each by one thread (so each is the same for any thread
  // count), up to `threads` at once.
  static void build_bvhs(std::vector<Job>& jobs, TriangleBvh::Layout layout, unsigned threads);
  // The instances in scene order (null BVHs placed nowhere) and their padded
  // world boxes, then the top tree over them (instances_ in its leaf order);
  // the BVHs move into triangle_bvhs_.
  void place_instances(const Scene& scene, Jobs& jobs);
  // Object `o` placing `mesh` (whose BVH is `bvh`) with rotation * linear `l`.
  [[nodiscard]] static MeshInstance mesh_instance(const Object& o, const glm::mat3& l, const Mesh& mesh,
                                                  const TriangleBvh& bvh);
  void build_top_tree(const std::vector<MeshInstance>& placed, const std::vector<Aabb>& boxes);

  // One packet of m coherent rays (triangle_instances_queries.cpp): 16 wide
  // if `wide16`, else 8 (AVX2) or 4. nearest_packet replaces the best so far
  // out[0, m) where a triangle is nearer; occluded_packet returns the mask
  // of blocked lanes, those of `done` (blocked already) among them.
  // How many of the `left` (>= 2) rays from `rays` on the next packet
  // takes, and whether it is 16 wide.
  [[nodiscard]] int packet_size(const Ray* rays, int left, bool& wide16) const;
  void nearest_packet(const Ray* rays, int m, bool wide16, HitRecord* out) const;
  [[nodiscard]] int occluded_packet(const Ray* rays, const float* t_max, int m, bool wide16, int done) const;

  IsaStrategy isa_;
  bool packets_ = false;  // batch queries in packets (and there is an instance)
  std::vector<std::unique_ptr<Mesh>> group_meshes_;          // triangle objects, world space
  std::vector<std::unique_ptr<TriangleBvh>> triangle_bvhs_;  // one per group and per Scene mesh used
  std::vector<MeshInstance> instances_;                      // in instance_tree_'s leaf order
  Bvh4 instance_tree_;                                       // over the instances' padded world boxes
  TriangleView view_;                                        // what the packet walks read
  std::size_t bytes_ = 0;
};

}  // namespace rt
