// World, part 4: the triangles. Runs of consecutive triangle objects become
// world-space meshes; each Scene mesh gets one BVH however many objects
// place it (rays are taken into its object space per instance); the
// instances get a tree of their world boxes.
#include <algorithm>
#include <atomic>
#include <cstdint>
#include <thread>
#include <cmath>
#include <memory>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/matrix.hpp>

#include "core/accel/world.h"

namespace rt {
namespace {

// An instance's world box, padded so that the float error of taking a ray
// into object space (about 1e-7 of the coordinates' size) never puts a
// triangle hit outside it.
Aabb padded(const Aabb& box) {
  const glm::vec3 e = box.hi - box.lo;
  const float c = std::max({std::fabs(box.lo.x), std::fabs(box.lo.y), std::fabs(box.lo.z), std::fabs(box.hi.x),
                            std::fabs(box.hi.y), std::fabs(box.hi.z)});
  const float pad = 1e-5f * (std::max({e.x, e.y, e.z}) + c) + 1e-30f;
  return Aabb{box.lo - pad, box.hi + pad};
}

Aabb transformed(const Aabb& b, const glm::mat3& l, const glm::vec3& position) {
  Aabb out;
  for (int corner = 0; corner < 8; ++corner) {
    const glm::vec3 p{(corner & 1) != 0 ? b.hi.x : b.lo.x, (corner & 2) != 0 ? b.hi.y : b.lo.y,
                      (corner & 4) != 0 ? b.hi.z : b.lo.z};
    out.grow(position + l * p);
  }
  return out;
}

void set_view(MeshInstance& mi, const TriangleBvh& bvh) {
  mi.nodes = bvh.nodes();
  mi.records = bvh.records();
  mi.blocks = bvh.blocks();
  mi.positions = bvh.positions();
}

}  // namespace

void World::prepare_triangles(TriangleBvh::Layout layout) {
  const std::vector<Object>& objects = scene_.objects;
  // 1. The world-space meshes of triangle runs, and one BVH job per run and
  // per Scene mesh that an object places.
  struct Job {
    const Mesh* mesh;
    std::unique_ptr<TriangleBvh> bvh;
  };
  std::vector<Job> jobs;
  std::vector<std::size_t> run_job(objects.size(), 0);  // first object of a run -> its job
  std::vector<std::size_t> mesh_job(scene_.meshes.size(), SIZE_MAX);
  for (std::size_t i = 0; i < objects.size();) {
    const Object& o = objects[i];
    if (o.shape == ShapeType::triangle) {
      // Vertices into world space exactly as one triangle alone would be,
      // so a run renders as its triangles one by one.
      std::size_t end = i;
      while (end < objects.size() && objects[end].shape == ShapeType::triangle) ++end;
      auto mesh = std::make_unique<Mesh>();
      mesh->positions.reserve(3 * (end - i));
      mesh->indices.reserve(3 * (end - i));
      for (std::size_t k = i; k < end; ++k) {
        const Object& t = objects[k];
        const glm::mat3 to_world = glm::mat3_cast(glm::normalize(t.rotation));
        for (const glm::vec3& v : t.vertices) {
          mesh->indices.push_back(static_cast<std::uint32_t>(mesh->positions.size()));
          mesh->positions.push_back(t.position + to_world * v);
        }
      }
      triangle_bytes_ += mesh->positions.capacity() * sizeof(glm::vec3) + mesh->indices.capacity() * sizeof(std::uint32_t);
      run_job[i] = jobs.size();
      jobs.push_back(Job{mesh.get(), nullptr});
      group_meshes_.push_back(std::move(mesh));
      i = end;
      continue;
    }
    if (o.shape == ShapeType::mesh && o.mesh < scene_.meshes.size() && scene_.meshes[o.mesh] != nullptr &&
        mesh_job[o.mesh] == SIZE_MAX) {
      mesh_job[o.mesh] = jobs.size();
      jobs.push_back(Job{scene_.meshes[o.mesh].get(), nullptr});
    }
    ++i;
  }
  if (jobs.empty()) return;

  // 2. The BVHs, each by one thread (so each is the same for any thread
  // count): a glTF scene has tens of meshes.
  // Each BVH may use every hardware thread too (a large mesh's build takes up to four).
  const unsigned threads = std::max(1u, std::thread::hardware_concurrency());
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t j = next++; j < jobs.size(); j = next++) {
      const Mesh& m = *jobs[j].mesh;
      jobs[j].bvh = std::make_unique<TriangleBvh>(m.positions.data(), m.positions.size(), m.indices.data(),
                                                  m.triangle_count(), layout, threads);
    }
  };
  const std::size_t pool_size = std::min<std::size_t>(jobs.size(), threads);
  if (pool_size > 1) {
    std::vector<std::thread> pool;
    for (std::size_t t = 1; t < pool_size; ++t) pool.emplace_back(work);
    work();
    for (std::thread& t : pool) t.join();
  } else {
    work();
  }

  // 3. The instances, in scene order.
  std::vector<MeshInstance> placed;
  std::vector<Aabb> boxes;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const Object& o = objects[i];
    if (o.shape == ShapeType::triangle) {
      if (i > 0 && objects[i - 1].shape == ShapeType::triangle) continue;  // not a run's first
      const TriangleBvh& bvh = *jobs[run_job[i]].bvh;
      if (bvh.nodes() == nullptr) continue;
      MeshInstance mi;
      set_view(mi, bvh);
      mi.group = true;
      mi.object = static_cast<std::uint32_t>(i);
      placed.push_back(mi);
      boxes.push_back(padded(bvh.bounds()));
      continue;
    }
    if (o.shape != ShapeType::mesh || o.mesh >= scene_.meshes.size() || mesh_job[o.mesh] == SIZE_MAX) continue;
    const Mesh& mesh = *scene_.meshes[o.mesh];
    const TriangleBvh& bvh = *jobs[mesh_job[o.mesh]].bvh;
    if (bvh.nodes() == nullptr) continue;
    MeshInstance mi;
    set_view(mi, bvh);
    mi.object = static_cast<std::uint32_t>(i);
    if (mesh.normals.size() == mesh.positions.size()) mi.normals = mesh.normals.data();
    mi.indices = mesh.indices.data();
    const glm::mat3 l = glm::mat3_cast(glm::normalize(o.rotation)) * o.linear;
    mi.identity = l == glm::mat3(1.0f) && o.position == glm::vec3(0.0f);
    if (!mi.identity) {
      const glm::mat3 inv = glm::inverse(l);
      for (int c = 0; c < 3; ++c) {
        for (int r = 0; r < 3; ++r) mi.m[c * 3 + r] = inv[c][r];
      }
      for (int a = 0; a < 3; ++a) mi.position[a] = o.position[a];
      mi.normal_to_world = glm::transpose(inv);
    }
    placed.push_back(mi);
    boxes.push_back(padded(transformed(bvh.bounds(), l, o.position)));
  }
  for (Job& j : jobs) {
    triangle_bytes_ += j.bvh->bytes();
    triangle_bvhs_.push_back(std::move(j.bvh));
  }
  if (placed.empty()) return;
  // A leaf per instance: its box is what culls it.
  instance_tree_ = Bvh4::build(boxes, 1);
  instances_.resize(placed.size());
  for (std::size_t slot = 0; slot < placed.size(); ++slot) instances_[slot] = placed[instance_tree_.order[slot]];
  instance_tree_.order = {};
  triangle_view_.top = instance_tree_.nodes.data();
  triangle_view_.instances = instances_.data();
  triangle_bytes_ += instances_.capacity() * sizeof(MeshInstance) + instance_tree_.nodes.capacity() * sizeof(Bvh4Node);
}

}  // namespace rt
