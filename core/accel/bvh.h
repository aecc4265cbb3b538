#pragma once
// A 4-wide bounding volume hierarchy over axis-aligned boxes: built by binned
// SAH into a binary tree, then collapsed so every node holds up to four child
// boxes side by side and one SSE test covers them all. The tree only culls:
// it never decides a hit, so which primitive is hit (and at which t) stays
// exactly what the per-shape code computes.

#include <cstdint>
#include <limits>
#include <span>
#include <vector>

#include <glm/common.hpp>
#include <glm/vec3.hpp>

namespace rt {

struct Aabb {
  glm::vec3 lo{std::numeric_limits<float>::infinity()};
  glm::vec3 hi{-std::numeric_limits<float>::infinity()};

  // Inline: the SAH build calls it once per primitive per axis and level,
  // and out of line the call was a third of a 1M-triangle build.
  void grow(const Aabb& b) {
    lo = glm::min(lo, b.lo);
    hi = glm::max(hi, b.hi);
  }
  void grow(const glm::vec3& p) {
    lo = glm::min(lo, p);
    hi = glm::max(hi, p);
  }
  [[nodiscard]] glm::vec3 center() const { return (lo + hi) * 0.5f; }
  // Half the surface area (the SAH only compares areas); 0 for an empty box.
  [[nodiscard]] float half_area() const;
};

// Up to four children; the box of child i is (lo_x[i], lo_y[i], lo_z[i]) ..
// (hi_x[i], ...). Unused slots hold the empty box lo = +inf, hi = -inf, which
// the sign-ordered slab test below rejects for every ray. 128 bytes, two
// cache lines.
struct alignas(64) Bvh4Node {
  // Indexed by axis * 2 + (0 = lo, 1 = hi), four lanes each.
  float bounds[6][4];
  // Inner child: node index. Leaf child: kLeafBit | count << kCountShift | first.
  std::uint32_t child[4];
  std::uint32_t pad[4];
};
static_assert(sizeof(Bvh4Node) == 128);

inline constexpr std::uint32_t kLeafBit = 0x80000000u;
inline constexpr int kCountShift = 27;
inline constexpr std::uint32_t kFirstMask = (1u << kCountShift) - 1;
inline constexpr int kMaxLeafSize = 8;  // fits the 4-bit count field
// Enough for the deepest tree the builder makes (binary depth <= kMaxDepth
// plus the median splits below it, at most 3 siblings waiting per level):
// World checks stack_needed() against it when it builds the tree, and every
// push is asserted in debug and sanitizer builds.
inline constexpr int kTraversalStack = 256;

// What the builder sorts: one primitive's box and its index, 32 bytes (lo
// and hi fill an SSE register each, the index and a spare zero word in
// their fourth lanes). The build partitions an array of these in place, so
// binning a node streams its primitives instead of gathering them through
// an index array.
struct alignas(16) BuildRef {
  float lo[3];
  std::uint32_t index;
  float hi[3];
  std::uint32_t spare;  // 0, so that lo + hi is a plain 0 in the fourth lane

  [[nodiscard]] static BuildRef of(const Aabb& box, std::uint32_t index) {
    return BuildRef{{box.lo.x, box.lo.y, box.lo.z}, index, {box.hi.x, box.hi.y, box.hi.z}, 0};
  }
  [[nodiscard]] Aabb box() const { return Aabb{{lo[0], lo[1], lo[2]}, {hi[0], hi[1], hi[2]}}; }
  // The same float as Aabb::center()[axis] of box().
  [[nodiscard]] float center(int axis) const { return (lo[axis] + hi[axis]) * 0.5f; }
};
static_assert(sizeof(BuildRef) == 32);

struct Bvh4 {
  std::vector<Bvh4Node> nodes;      // nodes[0] is the root; empty when there are no boxes
  std::vector<std::uint32_t> order;  // leaf slot -> index into the boxes given to build (empty: see below)
  int depth = 0;                     // 4-wide levels from the root to the deepest node (0: no nodes)

  // Entries a depth-first traversal can hold at once: each level leaves at
  // most 3 siblings waiting, plus the node being popped.
  [[nodiscard]] int stack_needed() const { return 3 * depth + 1; }

  // `lanes`: how many primitives a leaf test covers at once, for the SAH's
  // leaf cost.
  [[nodiscard]] static Bvh4 build(std::span<const Aabb> boxes, int lanes = 1);
  // The same tree over refs (the boxes of build() with index i at refs[i]),
  // which it reorders into leaf order: leaf slot i is refs[i], and `order`
  // stays empty (refs[slot].index is what it would hold).
  [[nodiscard]] static Bvh4 build(std::span<BuildRef> refs, int lanes = 1);
};

}  // namespace rt
