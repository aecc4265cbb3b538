#pragma once
// A BVH over one mesh's triangles (object space): binned SAH into 4-wide
// nodes (core/bvh.h), leaves of up to eight triangles as compact records
// that name their vertices in the mesh's own position array. No vertex is
// copied: a million-triangle mesh costs its Mesh (positions + indices, about
// 18 bytes a triangle) plus 16 bytes a triangle of records plus the nodes
// (measured in docs/PERFORMANCE.md), inside the 64 bytes a triangle of
// issue 11. Triangles of zero area (a zero cross product, or not finite) are
// left out: they are never hit. Built once, read-only afterwards.

#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "core/bvh.h"

namespace rt {

// One triangle of a leaf: its three vertex indices and its index in the mesh.
struct TriangleRecord {
  std::uint32_t v[3];
  std::uint32_t prim;
};
static_assert(sizeof(TriangleRecord) == 16);

class TriangleBvh {
 public:
  // Over triangles [0, triangle_count) of `indices` (3 a triangle) into
  // `positions` (which must outlive the BVH); a triangle with an index
  // >= position_count is left out too (the codecs refuse those).
  TriangleBvh(const glm::vec3* positions, std::size_t position_count, const std::uint32_t* indices,
              std::size_t triangle_count);

  // nodes()[0] is the root; leaf codes are kLeafBit | count << kCountShift |
  // first record. Null when no triangle has area.
  [[nodiscard]] const Bvh4Node* nodes() const { return tree_.nodes.empty() ? nullptr : tree_.nodes.data(); }
  [[nodiscard]] const TriangleRecord* records() const { return records_.data(); }
  [[nodiscard]] std::size_t record_count() const { return records_.size(); }
  [[nodiscard]] std::size_t node_count() const { return tree_.nodes.size(); }
  [[nodiscard]] const glm::vec3* positions() const { return positions_; }
  // The box of every kept triangle (empty if none).
  [[nodiscard]] const Aabb& bounds() const { return bounds_; }
  [[nodiscard]] int depth() const { return tree_.depth; }
  // Bytes of what the build keeps (nodes and records).
  [[nodiscard]] std::size_t bytes() const;

 private:
  const glm::vec3* positions_;
  Bvh4 tree_;
  std::vector<TriangleRecord> records_;
  Aabb bounds_;
};

// Whether the triangle (a, b, c) has an area the renderer can use: a
// finite, nonzero cross product (what its normal is normalised from).
[[nodiscard]] bool triangle_has_area(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c);

}  // namespace rt
