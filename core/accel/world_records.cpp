// World, part 1: the scene's objects as the records the ray tests read
// (Prim, PacketObject) and the padded boxes the tree is built over.
#include "core/accel/world.h"

#include <immintrin.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <limits>
#include <vector>

#include <glm/gtc/quaternion.hpp>

namespace rt {
namespace {

// World box of an object, padded so that float error in the object-space
// test (rotation of the ray, the quadric) can never put a computed hit
// outside it: the tree must only cull what the per-shape test would miss.
Aabb object_box(const Object& o, const glm::mat3& to_world, float scene_extent) {
  glm::vec3 e;
  for (int i = 0; i < 3; ++i) {
    // to_world[j][i]: row i of column j, so world_i = sum_j to_world[j][i] * local_j.
    if (o.shape == ShapeType::ellipsoid) {
      float s = 0.0f;
      for (int j = 0; j < 3; ++j) s += (to_world[j][i] * o.size[j]) * (to_world[j][i] * o.size[j]);
      e[i] = std::sqrt(s);
    } else {
      float s = 0.0f;
      for (int j = 0; j < 3; ++j) s += std::fabs(to_world[j][i]) * o.size[j];
      e[i] = s;
    }
  }
  const float c = std::max({std::fabs(o.position.x), std::fabs(o.position.y), std::fabs(o.position.z)});
  const float pad = 1e-4f * std::max({e.x, e.y, e.z}) + 1e-5f * (c + scene_extent) + 1e-6f;
  e += pad;
  return Aabb{o.position - e, o.position + e};
}

}  // namespace

lanes::PacketObject World::packet_object(const Prim& p, const Aabb& box) {
  lanes::PacketObject b;
  b.shape = p.shape();
  b.index = p.index();
  for (int c = 0; c < 3; ++c) {
    for (int r = 0; r < 3; ++r) b.m[c * 3 + r] = p.to_local[c][r];
  }
  for (int a = 0; a < 3; ++a) {
    b.position[a] = p.position[a];
    b.size[a] = p.size[a];
    b.lo[a] = box.lo[a];
    b.hi[a] = box.hi[a];
  }
  return b;
}

float World::packet_cost(const Scene& scene) {
  // Per primitive tested, relative to an ellipsoid (measured: the box's slab
  // test and the plane's dot product cost about the same in the packet loop).
  // A mesh adds its triangle count (a packet would test them all), so a
  // mesh scene takes the tree path for its analytic part.
  float cost = 0.0f;
  for (const Object& o : scene.objects) {
    if (o.shape == ShapeType::mesh) {
      cost += o.mesh < scene.meshes.size() && scene.meshes[o.mesh]
                  ? static_cast<float>(scene.meshes[o.mesh]->triangle_count())
                  : 0.0f;
    } else {
      cost += 1.0f;
    }
  }
  return cost;
}

World::Bounded World::prepare_records(bool packets) {
  Bounded out;
  Aabb extent;
  auto analytic = [](const Object& o) { return o.shape != ShapeType::triangle && o.shape != ShapeType::mesh; };
  for (const Object& o : scene_.objects) {
    if (o.shape != ShapeType::plane && analytic(o)) extent.grow(o.position);
  }
  extent.grow(scene_.camera.position);
  const glm::vec3 span = extent.hi - extent.lo;
  const float scene_extent = std::max({span.x, span.y, span.z, 0.0f});

  for (std::size_t i = 0; i < scene_.objects.size(); ++i) {
    const Object& o = scene_.objects[i];
    if (!analytic(o)) continue;  // prepare_triangles()
    const glm::mat3 to_world = glm::mat3_cast(glm::normalize(o.rotation));
    Prim p;
    p.to_local = glm::transpose(to_world);
    p.position = o.position;
    p.tag = static_cast<std::uint32_t>(i) | static_cast<std::uint32_t>(o.shape) << kShapeShift;
    switch (o.shape) {
      case ShapeType::plane: p.size = glm::normalize(to_world * o.size); break;
      case ShapeType::ellipsoid: p.size = 1.0f / o.size; break;
      case ShapeType::box: p.size = o.size; break;
      case ShapeType::triangle:
      case ShapeType::mesh: break;
    }
    if (packets) {
      packet_objects_.push_back(
          packet_object(p, o.shape == ShapeType::plane ? Aabb{} : object_box(o, to_world, scene_extent)));
      ordered_.push_back(p);
    }
    if (o.shape == ShapeType::plane) {
      planes_.push_back(p);
    } else {
      out.prims.push_back(p);
      out.boxes.push_back(object_box(o, to_world, scene_extent));
    }
  }
  return out;
}

}  // namespace rt
