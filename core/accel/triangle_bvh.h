#pragma once
// A BVH over one mesh's triangles (object space): binned SAH into 4-wide
// nodes (core/accel/bvh.h), leaves of up to eight triangles as compact records
// that name their vertices in the mesh's own position array. No vertex is
// copied: a million-triangle mesh costs its Mesh (positions + indices, about
// 18 bytes a triangle) plus 16 bytes a triangle of records plus the nodes
// (measured in docs/PERFORMANCE.md), inside the 64 bytes a triangle of
// issue 11. Triangles of zero area (a zero cross product, or not finite) are
// left out: they are never hit. Built once, read-only afterwards.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <span>
#include <vector>

#include <glm/vec3.hpp>

#include "core/accel/bvh.h"

namespace rt {

// One triangle of a leaf: its three vertex indices and its index in the mesh.
struct TriangleRecord {
  std::uint32_t v[3];
  std::uint32_t prim;
};
static_assert(sizeof(TriangleRecord) == 16);

// Four leaf triangles' vertices side by side (SoA: v[k][lane], k = ax, ay,
// az, bx, ..., cz) and their mesh indices: what a leaf test loads without
// a gather. 160 bytes, 40 a triangle.
struct alignas(16) TriangleBlock {
  float v[9][4];
  std::uint32_t prim[4];
};
static_assert(sizeof(TriangleBlock) == 160);

class TriangleBvh {
 public:
  // How leaves hold their triangles: `copied` into TriangleBlocks (faster:
  // no gather, a leaf of up to four in one block; about 43 bytes a
  // triangle with the padding) or `indexed`
  // (16-byte records naming the mesh's vertices). `automatic` copies up to
  // kCopyLimit triangles, so that a million-triangle mesh stays within 64
  // bytes a triangle with its Mesh.
  enum class Layout : std::uint8_t { automatic, copied, indexed };
  static constexpr std::size_t kCopyLimit = std::size_t{1} << 19;
  // From this many triangles the build runs on up to four threads (of the
  // `threads` it is given).
  static constexpr std::size_t kParallelMin = std::size_t{1} << 16;

  // Over triangles [0, triangle_count) of `indices` (3 a triangle) into
  // `positions` (which must outlive the BVH); a triangle with an index
  // >= position_count is left out too (the codecs refuse those).
  // `threads`: how many threads the build may use (0 counts as 1); the
  // tree, records and blocks are the same for any count.
  TriangleBvh(const glm::vec3* positions, std::size_t position_count, const std::uint32_t* indices,
              std::size_t triangle_count, Layout layout = Layout::automatic, unsigned threads = 1);

  // nodes()[0] is the root; leaf codes are kLeafBit | count << kCountShift |
  // first record. Null when no triangle has area.
  [[nodiscard]] const Bvh4Node* nodes() const { return tree_.nodes.empty() ? nullptr : tree_.nodes.data(); }
  // Leaf slot i is record i (indexed) or lane i % 4 of block i / 4
  // (copied; the other array is empty).
  [[nodiscard]] const TriangleRecord* records() const { return records_.empty() ? nullptr : records_.data(); }
  [[nodiscard]] const TriangleBlock* blocks() const { return blocks_.empty() ? nullptr : blocks_.data(); }
  // The mesh index of leaf slot i.
  [[nodiscard]] std::uint32_t prim(std::size_t slot) const {
    return records_.empty() ? blocks_[slot / 4].prim[slot % 4] : records_[slot].prim;
  }
  [[nodiscard]] std::size_t record_count() const { return records_.size(); }
  [[nodiscard]] std::size_t block_count() const { return blocks_.size(); }
  [[nodiscard]] std::size_t node_count() const { return tree_.nodes.size(); }
  [[nodiscard]] const glm::vec3* positions() const { return positions_; }
  // The box of every kept triangle (empty if none).
  [[nodiscard]] const Aabb& bounds() const { return bounds_; }
  [[nodiscard]] int depth() const { return tree_.depth; }
  // Bytes of what the build keeps (nodes and records).
  [[nodiscard]] std::size_t bytes() const;

 private:
  // The construction steps, in order. The kept triangles' build refs (in
  // mesh order, `count` of them at the start of `store`) and their box.
  struct KeptRefs {
    std::unique_ptr<BuildRef[]> store;
    std::size_t count = 0;
    Aabb bounds;
  };
  [[nodiscard]] static KeptRefs kept_refs(const glm::vec3* positions, std::size_t position_count,
                                          const std::uint32_t* indices, std::size_t triangle_count,
                                          unsigned threads);
  // Reorders refs (see Bvh4::build) on up to `threads` threads (>= 1).
  [[nodiscard]] static Bvh4 build_tree(std::span<BuildRef> refs, unsigned threads);
  // The leaves as records_ (Layout::indexed) or blocks_ (Layout::copied),
  // from refs in leaf order.
  void index_leaves(std::span<const BuildRef> refs, const std::uint32_t* indices);
  void copy_leaves(std::span<const BuildRef> refs, const glm::vec3* positions, const std::uint32_t* indices);

  const glm::vec3* positions_;
  Bvh4 tree_;
  std::vector<TriangleRecord> records_;
  std::vector<TriangleBlock> blocks_;
  Aabb bounds_;
};

// Whether the triangle (a, b, c) has an area the renderer can use: a
// finite, nonzero cross product (what its normal is normalised from).
[[nodiscard]] bool triangle_has_area(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c);

}  // namespace rt
