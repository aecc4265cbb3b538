// World, part 4: the triangles. Runs of consecutive triangle objects become
// world-space meshes; each Scene mesh gets one BVH however many objects
// place it (rays are taken into its object space per instance); the
// instances get a tree of their world boxes.
#include <algorithm>
#include <cmath>
#include <memory>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/matrix.hpp>

#include "core/world.h"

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
  mi.positions = bvh.positions();
}

}  // namespace

void World::prepare_triangles() {
  const std::vector<Object>& objects = scene_.objects;
  std::vector<MeshInstance> placed;
  std::vector<Aabb> boxes;
  std::vector<const TriangleBvh*> mesh_bvh(scene_.meshes.size(), nullptr);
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
      auto bvh = std::make_unique<TriangleBvh>(mesh->positions.data(), mesh->positions.size(), mesh->indices.data(),
                                               end - i);
      if (bvh->nodes() != nullptr) {
        MeshInstance mi;
        set_view(mi, *bvh);
        mi.group = true;
        mi.object = static_cast<std::uint32_t>(i);
        placed.push_back(mi);
        boxes.push_back(padded(bvh->bounds()));
      }
      triangle_bytes_ += mesh->positions.capacity() * sizeof(glm::vec3) +
                         mesh->indices.capacity() * sizeof(std::uint32_t) + bvh->bytes();
      group_meshes_.push_back(std::move(mesh));
      triangle_bvhs_.push_back(std::move(bvh));
      i = end;
      continue;
    }
    if (o.shape == ShapeType::mesh && o.mesh < scene_.meshes.size() && scene_.meshes[o.mesh] != nullptr) {
      const Mesh& mesh = *scene_.meshes[o.mesh];
      if (mesh_bvh[o.mesh] == nullptr) {
        triangle_bvhs_.push_back(std::make_unique<TriangleBvh>(mesh.positions.data(), mesh.positions.size(),
                                                               mesh.indices.data(), mesh.triangle_count()));
        mesh_bvh[o.mesh] = triangle_bvhs_.back().get();
        triangle_bytes_ += triangle_bvhs_.back()->bytes();
      }
      const TriangleBvh& bvh = *mesh_bvh[o.mesh];
      if (bvh.nodes() != nullptr) {
        MeshInstance mi;
        set_view(mi, bvh);
        mi.object = static_cast<std::uint32_t>(i);
        if (mesh.normals.size() == mesh.positions.size()) mi.normals = mesh.normals.data();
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
    }
    ++i;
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
