#include "core/triangle_bvh.h"

#include <cassert>
#include <cmath>

#include <glm/geometric.hpp>

namespace rt {

bool triangle_has_area(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) {
  const glm::vec3 n = glm::cross(b - a, c - a);
  const float len2 = glm::dot(n, n);
  return std::isfinite(len2) && len2 > 0.0f && std::isfinite(a.x + a.y + a.z + b.x + b.y + b.z + c.x + c.y + c.z);
}

TriangleBvh::TriangleBvh(const glm::vec3* positions, std::size_t position_count, const std::uint32_t* indices,
                         std::size_t triangle_count)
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
  records_.resize(kept.size());
  for (std::size_t slot = 0; slot < kept.size(); ++slot) {
    const std::uint32_t t = kept[tree_.order[slot]];
    records_[slot] = TriangleRecord{{indices[3 * t], indices[3 * t + 1], indices[3 * t + 2]}, t};
  }
  tree_.order = {};  // the records carry the triangle index
  tree_.nodes.shrink_to_fit();
}

std::size_t TriangleBvh::bytes() const {
  return tree_.nodes.capacity() * sizeof(Bvh4Node) + records_.capacity() * sizeof(TriangleRecord);
}

}  // namespace rt
