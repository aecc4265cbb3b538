// AnalyticObjects, construction: the scene's analytic objects as the records
// the ray tests read (Prim, PacketObject), the padded boxes the tree is built
// over, the 4-wide BVH with its leaves as single records or same-shape
// blocks, and the view of it the AVX2 traversal reads.
#include "core/accel/analytic_objects.h"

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

bool analytic(const Object& o) { return o.shape != ShapeType::triangle && o.shape != ShapeType::mesh; }

// The largest side of the box around the bounded objects' centres and the
// camera (what object_box pads by).
float scene_extent(const Scene& scene) {
  Aabb extent;
  for (const Object& o : scene.objects) {
    if (o.shape != ShapeType::plane && analytic(o)) extent.grow(o.position);
  }
  extent.grow(scene.camera.position);
  const glm::vec3 span = extent.hi - extent.lo;
  return std::max({span.x, span.y, span.z, 0.0f});
}

}  // namespace

AnalyticObjects::AnalyticObjects(const Scene& scene, bool packets, IsaStrategy isa)
    : isa_(isa), packet_path_(packets) {
  const Bounded bounded = prepare_records(scene);
  build_tree(bounded);
  if (tree_packets()) build_tree_view();
}

lanes::PacketObject AnalyticObjects::packet_object(const Prim& p, const Aabb& box) {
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

float AnalyticObjects::packet_cost(const Scene& scene) {
  // Relative to an ellipsoid (measured: the box's slab test and the plane's
  // dot product cost about the same in the packet loop). A mesh scene thus
  // takes the tree path for its analytic part.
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

AnalyticObjects::Bounded AnalyticObjects::prepare_records(const Scene& scene) {
  Bounded out;
  const float extent = scene_extent(scene);
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const Object& o = scene.objects[i];
    if (!analytic(o)) continue;  // TriangleInstances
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
    if (packet_path_) {
      packet_objects_.push_back(
          packet_object(p, o.shape == ShapeType::plane ? Aabb{} : object_box(o, to_world, extent)));
      ordered_.push_back(p);
    }
    if (o.shape == ShapeType::plane) {
      planes_.push_back(p);
    } else {
      out.prims.push_back(p);
      out.boxes.push_back(object_box(o, to_world, extent));
    }
  }
  return out;
}

void AnalyticObjects::build_tree(const Bounded& bounded) {
  // Costed as one object per test: a single object per leaf lets the node
  // test cull each object by its box, which measured faster than 4-wide
  // leaves on both the 5-object course scenes and the 10k-object stress
  // scene. Leaves that still hold several objects are tested as blocks.
  bvh_ = Bvh4::build(bounded.boxes, 1);
  assert(bvh_.stack_needed() <= kTraversalStack);

  // A leaf of one object keeps it as a scalar Prim (one cache line); a
  // larger leaf becomes blocks of one shape (four lines each, tested at
  // once). Leaf codes change from (first object, count) to (single, count 0)
  // or (first block, block count).
  for (Bvh4Node& node : bvh_.nodes) {
    for (std::uint32_t& code : node.child) {
      if ((code & kLeafBit) == 0) continue;
      const std::uint32_t first = code & kFirstMask, count = (code & ~kLeafBit) >> kCountShift;
      if (count == 1) {
        code = kLeafBit | static_cast<std::uint32_t>(singles_.size());
        singles_.push_back(bounded.prims[bvh_.order[first]]);
      } else {
        code = add_blocks(bounded, first, count);
      }
    }
  }
}

// The leaf's ellipsoids, then its boxes, four to a block; unused lanes have
// a NaN position, which misses every ray.
std::uint32_t AnalyticObjects::add_blocks(const Bounded& bounded, std::uint32_t first, std::uint32_t count) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const auto first_block = static_cast<std::uint32_t>(blocks_.size());
  for (const ShapeType shape : {ShapeType::ellipsoid, ShapeType::box}) {
    int lane = kLanes;
    for (std::uint32_t i = first; i < first + count; ++i) {
      const std::uint32_t k = bvh_.order[i];
      if (bounded.prims[k].shape() != shape) continue;
      if (lane == kLanes) {
        Block b;
        b.shape = shape;
        for (__m128& v : b.lanes.m) v = _mm_setzero_ps();
        for (int a = 0; a < 3; ++a) {
          b.lanes.position[a] = _mm_set1_ps(nan);
          b.lanes.size[a] = _mm_set1_ps(1.0f);
        }
        blocks_.push_back(b);
        prims_.resize(blocks_.size() * kLanes, Prim{});
        lane = 0;
      }
      set_lane(bounded.prims[k], lane);
      ++lane;
    }
  }
  const auto n_blocks = static_cast<std::uint32_t>(blocks_.size()) - first_block;
  return kLeafBit | n_blocks << kCountShift | first_block;
}

void AnalyticObjects::set_lane(const Prim& p, int lane) {
  Block& b = blocks_.back();
  auto set = [&](__m128& v, float x) {
    alignas(16) float f[4];
    _mm_store_ps(f, v);
    f[lane] = x;
    v = _mm_load_ps(f);
  };
  for (int c = 0; c < 3; ++c) {
    for (int r = 0; r < 3; ++r) set(b.lanes.m[c * 3 + r], p.to_local[c][r]);
  }
  for (int a = 0; a < 3; ++a) {
    set(b.lanes.position[a], p.position[a]);
    set(b.lanes.size[a], p.size[a]);
  }
  const std::size_t slot = (blocks_.size() - 1) * kLanes + static_cast<std::size_t>(lane);
  prims_[slot] = p;
}

void AnalyticObjects::build_tree_view() {
  static_assert(sizeof(Prim) == lanes::kRecordFloats * sizeof(float) && offsetof(Prim, to_local) == 0 &&
                offsetof(Prim, position) == 9 * sizeof(float) && offsetof(Prim, size) == 12 * sizeof(float) &&
                offsetof(Prim, tag) == 15 * sizeof(float) && kShapeShift == lanes::kRecordShapeShift);
  for (const Prim& p : planes_) {
    plane_objects_.push_back(packet_object(p, Aabb{}));
    plane_index_.push_back(p.index());
  }
  block_used_.assign(blocks_.size(), 0);
  for (std::size_t b = 0; b < blocks_.size(); ++b) {
    alignas(16) float x[4];
    _mm_store_ps(x, blocks_[b].lanes.position[0]);
    for (int l = 0; l < kLanes; ++l) {
      if (!std::isnan(x[l])) ++block_used_[b];  // lanes fill from 0
    }
  }
  tree_view_.nodes = bvh_.nodes.empty() ? nullptr : bvh_.nodes.data();
  tree_view_.singles = reinterpret_cast<const float*>(singles_.data());
  tree_view_.block_records = reinterpret_cast<const float*>(prims_.data());
  tree_view_.block_used = block_used_.data();
  tree_view_.planes = plane_objects_.data();
  tree_view_.plane_index = plane_index_.data();
  tree_view_.plane_count = plane_objects_.size();
}

}  // namespace rt
