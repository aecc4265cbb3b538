#include "core/triangle_bvh.h"

#include <cassert>
#include <cmath>
#include <utility>

#include <glm/geometric.hpp>

namespace rt {

bool triangle_has_area(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) {
  const glm::vec3 n = glm::cross(b - a, c - a);
  const float len2 = glm::dot(n, n);
  return std::isfinite(len2) && len2 > 0.0f && std::isfinite(a.x + a.y + a.z + b.x + b.y + b.z + c.x + c.y + c.z);
}

TriangleBvh::TriangleBvh(const glm::vec3* positions, std::size_t position_count, const std::uint32_t* indices,
                         std::size_t triangle_count, Layout layout)
    : positions_(positions) {
  std::vector<Aabb> boxes;
  std::vector<std::uint32_t> kept;
  boxes.reserve(triangle_count);
  kept.reserve(triangle_count);
  for (std::size_t i = 0; i < triangle_count; ++i) {
    if (indices[3 * i] >= position_count || indices[3 * i + 1] >= position_count ||
        indices[3 * i + 2] >= position_count) {
      continue;
    }
    const glm::vec3& a = positions[indices[3 * i]];
    const glm::vec3& b = positions[indices[3 * i + 1]];
    const glm::vec3& c = positions[indices[3 * i + 2]];
    if (!triangle_has_area(a, b, c)) continue;
    Aabb box;
    box.grow(a);
    box.grow(b);
    box.grow(c);
    bounds_.grow(box);
    boxes.push_back(box);
    kept.push_back(static_cast<std::uint32_t>(i));
  }
  // Leaves are tested four triangles at a time (single rays), so the SAH
  // costs a leaf by its groups of four.
  tree_ = Bvh4::build(boxes, 4);
  assert(tree_.stack_needed() <= kTraversalStack);
  if (layout == Layout::automatic) layout = kept.size() <= kCopyLimit ? Layout::copied : Layout::indexed;
  if (layout == Layout::indexed) {
    records_.resize(kept.size());
    for (std::size_t slot = 0; slot < kept.size(); ++slot) {
      const std::uint32_t t = kept[tree_.order[slot]];
      records_[slot] = TriangleRecord{{indices[3 * t], indices[3 * t + 1], indices[3 * t + 2]}, t};
    }
  } else {
    // Each leaf placed so that it spans as few blocks as it can (a leaf of
    // up to four in one block, a larger one from a block's start): one
    // kernel call a block. Unused lanes keep all-zero vertices (zero area,
    // never hit; the leaf's lane mask drops them anyway).
    std::size_t cursor = 0;
    std::vector<std::pair<std::uint32_t*, std::size_t>> moves;  // leaf code, its new first slot
    for (Bvh4Node& node : tree_.nodes) {
      for (std::uint32_t& code : node.child) {
        if ((code & kLeafBit) == 0) continue;
        const std::uint32_t count = (code & ~kLeafBit) >> kCountShift;
        if (count > 4 || cursor % 4 + count > 4) cursor = (cursor + 3) / 4 * 4;
        moves.emplace_back(&code, cursor);
        cursor += count;
      }
    }
    blocks_.assign((cursor + 3) / 4, TriangleBlock{});
    for (const auto& [code, slot0] : moves) {
      const std::uint32_t first = *code & kFirstMask, count = (*code & ~kLeafBit) >> kCountShift;
      for (std::uint32_t i = 0; i < count; ++i) {
        const std::uint32_t t = kept[tree_.order[first + i]];
        const std::size_t slot = slot0 + i;
        TriangleBlock& b = blocks_[slot / 4];
        const std::size_t lane = slot % 4;
        for (int k = 0; k < 3; ++k) {
          const glm::vec3& p = positions[indices[3 * t + static_cast<std::size_t>(k)]];
          for (int a = 0; a < 3; ++a) b.v[k * 3 + a][lane] = p[a];
        }
        b.prim[lane] = t;
      }
      assert(slot0 <= kFirstMask);
      *code = kLeafBit | count << kCountShift | static_cast<std::uint32_t>(slot0);
    }
  }
  tree_.order = {};  // the records carry the triangle index
  tree_.nodes.shrink_to_fit();
}

std::size_t TriangleBvh::bytes() const {
  return tree_.nodes.capacity() * sizeof(Bvh4Node) + records_.capacity() * sizeof(TriangleRecord) +
         blocks_.capacity() * sizeof(TriangleBlock);
}

}  // namespace rt
