// TriangleInstances, construction: the world-space meshes of triangle runs,
// one BVH per run and per Scene mesh used (built in parallel, one thread a
// BVH), the instances and their top-level tree.
#include "core/accel/triangle_instances.h"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <memory>
#include <thread>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/matrix.hpp>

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

bool places_mesh(const Scene& scene, const Object& o) {
  return o.shape == ShapeType::mesh && o.mesh < scene.meshes.size() && scene.meshes[o.mesh] != nullptr;
}

}  // namespace

TriangleInstances::TriangleInstances(const Scene& scene, TriangleBvh::Layout layout, unsigned threads,
                                     bool packets, IsaStrategy isa)
    : isa_(isa) {
  Jobs jobs = plan_jobs(scene);
  if (!jobs.list.empty()) {
    build_bvhs(jobs.list, layout, threads);
    place_instances(scene, jobs);
  }
  packets_ = packets && !instances_.empty();
}

std::unique_ptr<Mesh> TriangleInstances::group_mesh(const std::vector<Object>& objects, std::size_t first,
                                                    std::size_t end) {
  // Vertices into world space exactly as one triangle alone would be, so a
  // run renders as its triangles one by one.
  auto mesh = std::make_unique<Mesh>();
  mesh->positions.reserve(3 * (end - first));
  mesh->indices.reserve(3 * (end - first));
  for (std::size_t k = first; k < end; ++k) {
    const Object& t = objects[k];
    const glm::mat3 to_world = glm::mat3_cast(glm::normalize(t.rotation));
    for (const glm::vec3& v : t.vertices) {
      mesh->indices.push_back(static_cast<std::uint32_t>(mesh->positions.size()));
      mesh->positions.push_back(t.position + to_world * v);
    }
  }
  bytes_ += mesh->positions.capacity() * sizeof(glm::vec3) + mesh->indices.capacity() * sizeof(std::uint32_t);
  return mesh;
}

TriangleInstances::Jobs TriangleInstances::plan_jobs(const Scene& scene) {
  const std::vector<Object>& objects = scene.objects;
  Jobs jobs;
  jobs.run_job.assign(objects.size(), 0);
  jobs.mesh_job.assign(scene.meshes.size(), SIZE_MAX);
  for (std::size_t i = 0; i < objects.size();) {
    const Object& o = objects[i];
    if (o.shape == ShapeType::triangle) {
      std::size_t end = i;
      while (end < objects.size() && objects[end].shape == ShapeType::triangle) ++end;
      std::unique_ptr<Mesh> mesh = group_mesh(objects, i, end);
      jobs.run_job[i] = jobs.list.size();
      jobs.list.push_back(Job{mesh.get(), nullptr});
      group_meshes_.push_back(std::move(mesh));
      i = end;
      continue;
    }
    if (places_mesh(scene, o) && jobs.mesh_job[o.mesh] == SIZE_MAX) {
      jobs.mesh_job[o.mesh] = jobs.list.size();
      jobs.list.push_back(Job{scene.meshes[o.mesh].get(), nullptr});
    }
    ++i;
  }
  return jobs;
}

// A glTF scene has tens of meshes: they share the threads, one a BVH; a
// single large mesh's build uses up to four of them itself.
void TriangleInstances::build_bvhs(std::vector<Job>& jobs, TriangleBvh::Layout layout, unsigned threads) {
  std::atomic<std::size_t> next{0};
  auto work = [&] {
    for (std::size_t j = next++; j < jobs.size(); j = next++) {
      const Mesh& m = *jobs[j].mesh;
      jobs[j].bvh = std::make_unique<TriangleBvh>(m.positions.data(), m.positions.size(), m.indices.data(),
                                                  m.triangle_count(), layout, threads);
    }
  };
  const std::size_t pool_size = std::min<std::size_t>(jobs.size(), std::max(1u, threads));
  if (pool_size > 1) {
    std::vector<std::thread> pool;
    for (std::size_t t = 1; t < pool_size; ++t) pool.emplace_back(work);
    work();
    for (std::thread& t : pool) t.join();
  } else {
    work();
  }
}

// A placed Scene mesh: its BVH, vertex normals and indices, and the world ->
// object transform of its rotation and linear part (none for the identity).
MeshInstance TriangleInstances::mesh_instance(const Object& o, const glm::mat3& l, const Mesh& mesh,
                                              const TriangleBvh& bvh) {
  MeshInstance mi;
  set_view(mi, bvh);
  if (mesh.normals.size() == mesh.positions.size()) mi.normals = mesh.normals.data();
  mi.indices = mesh.indices.data();
  mi.identity = l == glm::mat3(1.0f) && o.position == glm::vec3(0.0f);
  if (!mi.identity) {
    const glm::mat3 inv = glm::inverse(l);
    for (int c = 0; c < 3; ++c) {
      for (int r = 0; r < 3; ++r) mi.m[c * 3 + r] = inv[c][r];
    }
    for (int a = 0; a < 3; ++a) mi.position[a] = o.position[a];
    mi.normal_to_world = glm::transpose(inv);
  }
  return mi;
}

void TriangleInstances::place_instances(const Scene& scene, Jobs& jobs) {
  const std::vector<Object>& objects = scene.objects;
  std::vector<MeshInstance> placed;
  std::vector<Aabb> boxes;
  for (std::size_t i = 0; i < objects.size(); ++i) {
    const Object& o = objects[i];
    if (o.shape == ShapeType::triangle) {
      if (i > 0 && objects[i - 1].shape == ShapeType::triangle) continue;  // not a run's first
      const TriangleBvh& bvh = *jobs.list[jobs.run_job[i]].bvh;
      if (bvh.nodes() == nullptr) continue;
      MeshInstance mi;
      set_view(mi, bvh);
      mi.group = true;
      mi.object = static_cast<std::uint32_t>(i);
      placed.push_back(mi);
      boxes.push_back(padded(bvh.bounds()));
      continue;
    }
    if (o.shape != ShapeType::mesh || o.mesh >= scene.meshes.size() || jobs.mesh_job[o.mesh] == SIZE_MAX) continue;
    const TriangleBvh& bvh = *jobs.list[jobs.mesh_job[o.mesh]].bvh;
    if (bvh.nodes() == nullptr) continue;
    const glm::mat3 l = glm::mat3_cast(glm::normalize(o.rotation)) * o.linear;
    MeshInstance mi = mesh_instance(o, l, *scene.meshes[o.mesh], bvh);
    mi.object = static_cast<std::uint32_t>(i);
    placed.push_back(mi);
    boxes.push_back(padded(transformed(bvh.bounds(), l, o.position)));
  }
  for (Job& j : jobs.list) {
    bytes_ += j.bvh->bytes();
    triangle_bvhs_.push_back(std::move(j.bvh));
  }
  if (!placed.empty()) build_top_tree(placed, boxes);
}

// A leaf per instance: its box is what culls it.
void TriangleInstances::build_top_tree(const std::vector<MeshInstance>& placed, const std::vector<Aabb>& boxes) {
  instance_tree_ = Bvh4::build(boxes, 1);
  instances_.resize(placed.size());
  for (std::size_t slot = 0; slot < placed.size(); ++slot) instances_[slot] = placed[instance_tree_.order[slot]];
  instance_tree_.order = {};
  view_.top = instance_tree_.nodes.data();
  view_.instances = instances_.data();
  bytes_ += instances_.capacity() * sizeof(MeshInstance) + instance_tree_.nodes.capacity() * sizeof(Bvh4Node);
}

}  // namespace rt
