// World, part 2: the acceleration structures: the 4-wide BVH over the
// bounded objects with its leaves as single records or same-shape blocks,
// and the view of it the AVX2 traversal reads.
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

void World::build_tree(const Bounded& bounded) {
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
  const float nan = std::numeric_limits<float>::quiet_NaN();
  for (Bvh4Node& node : bvh_.nodes) {
    for (std::uint32_t& code : node.child) {
      if ((code & kLeafBit) == 0) continue;
      const std::uint32_t first = code & kFirstMask, count = (code & ~kLeafBit) >> kCountShift;
      if (count == 1) {
        code = kLeafBit | static_cast<std::uint32_t>(singles_.size());
        singles_.push_back(bounded.prims[bvh_.order[first]]);
        continue;
      }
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
              b.lanes.position[a] = _mm_set1_ps(nan);  // unused lanes miss every ray
              b.lanes.size[a] = _mm_set1_ps(1.0f);
            }
            blocks_.push_back(b);
            prims_.resize(blocks_.size() * kLanes, Prim{});
            lane = 0;
          }
          Block& b = blocks_.back();
          const Prim& p = bounded.prims[k];
          auto set_lane = [&](__m128& v, float x) {
            alignas(16) float f[4];
            _mm_store_ps(f, v);
            f[lane] = x;
            v = _mm_load_ps(f);
          };
          for (int c = 0; c < 3; ++c) {
            for (int r = 0; r < 3; ++r) set_lane(b.lanes.m[c * 3 + r], p.to_local[c][r]);
          }
          for (int a = 0; a < 3; ++a) {
            set_lane(b.lanes.position[a], p.position[a]);
            set_lane(b.lanes.size[a], p.size[a]);
          }
          const std::size_t slot = (blocks_.size() - 1) * kLanes + static_cast<std::size_t>(lane);
          prims_[slot] = p;
          ++lane;
        }
      }
      const auto n_blocks = static_cast<std::uint32_t>(blocks_.size()) - first_block;
      code = kLeafBit | n_blocks << kCountShift | first_block;
    }
  }
}

void World::build_tree_view() {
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
