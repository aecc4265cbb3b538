#include "core/bvh.h"

#include <algorithm>
#include <array>

#include <glm/common.hpp>

namespace rt {

float Aabb::half_area() const {
  const glm::vec3 e = hi - lo;
  if (!(e.x >= 0.0f && e.y >= 0.0f && e.z >= 0.0f)) return 0.0f;
  return e.x * e.y + e.y * e.z + e.z * e.x;
}

namespace {

// SAH costs relative to one 4-wide node test. Leaves are tested `lanes`
// primitives at a time (a rotation into object space plus the quadric or the
// slabs, for all lanes at once), which costs about two node tests.
constexpr float kTraversalCost = 1.0f;
constexpr float kPrimitiveCost = 2.0f;
constexpr int kBins = 16;
// Past this binary depth the builder splits at the median, which bounds the
// depth (and so the traversal stack) for any input.
constexpr int kMaxDepth = 48;
// Below kMaxDepth only median splits, which halve a count of at most 2^32
// boxes: the binary depth (and so the 4-wide one) stays under kMaxDepth + 33,
// and the traversal stack of 3 waiting siblings a level fits.
static_assert(3 * (kMaxDepth + 33) + 1 <= kTraversalStack);

struct BinaryNode {
  Aabb box;
  int left = -1, right = -1;  // both -1 for a leaf
  std::uint32_t first = 0, count = 0;
  [[nodiscard]] bool leaf() const { return left < 0; }
};

class Builder {
 public:
  Builder(std::span<const Aabb> boxes, int lanes) : boxes_(boxes), lanes_(static_cast<std::uint32_t>(lanes)) {
    centers_.reserve(boxes.size());
    for (const Aabb& b : boxes) centers_.push_back(b.center());
    order_.resize(boxes.size());
    for (std::uint32_t i = 0; i < order_.size(); ++i) order_[i] = i;
    nodes_.reserve(2 * boxes.size());
  }

  Bvh4 run() {
    Bvh4 out;
    if (boxes_.empty()) return out;
    build(0, static_cast<std::uint32_t>(boxes_.size()), 0);
    out.nodes.reserve(nodes_.size() / 2 + 1);
    collapse(0, out, 1);
    out.order = std::move(order_);
    return out;
  }

 private:
  int make_leaf(const Aabb& box, std::uint32_t first, std::uint32_t count) {
    nodes_.push_back(BinaryNode{box, -1, -1, first, count});
    return static_cast<int>(nodes_.size() - 1);
  }

  // Builds the subtree of order_[first, first + count) and returns its index.
  int build(std::uint32_t first, std::uint32_t count, int depth) {
    Aabb box, centers;
    for (std::uint32_t i = first; i < first + count; ++i) {
      box.grow(boxes_[order_[i]]);
      centers.grow(centers_[order_[i]]);
    }
    if (count == 1) return make_leaf(box, first, count);

    std::uint32_t mid = 0;
    if (depth < kMaxDepth) mid = sah_split(box, centers, first, count);
    if (mid == 0) {
      // No split pays off (or none exists): a leaf if it fits, else the median.
      if (count <= kMaxLeafSize && depth < kMaxDepth) return make_leaf(box, first, count);
      const glm::vec3 e = centers.hi - centers.lo;
      const int axis = e.x >= e.y && e.x >= e.z ? 0 : (e.y >= e.z ? 1 : 2);
      mid = first + count / 2;
      std::nth_element(order_.begin() + first, order_.begin() + mid, order_.begin() + first + count,
                       [&](std::uint32_t a, std::uint32_t b) { return centers_[a][axis] < centers_[b][axis]; });
    }
    const int self = static_cast<int>(nodes_.size());
    nodes_.push_back(BinaryNode{box, -1, -1, first, count});
    const int l = build(first, mid - first, depth + 1);
    const int r = build(mid, first + count - mid, depth + 1);
    nodes_[self].left = l;
    nodes_[self].right = r;
    return self;
  }

  // Partitions by the cheapest binned SAH plane and returns the start of the
  // right half, or 0 when a leaf is cheaper or the centres cannot be split.
  std::uint32_t sah_split(const Aabb& box, const Aabb& centers, std::uint32_t first, std::uint32_t count) {
    float best_cost = leaf_cost(count);
    int best_axis = -1, best_bin = 0;
    const float parent_area = box.half_area();
    // One pass over the primitives bins them on all three axes (the bins are
    // min/max and counts: the same whatever the order, so the same tree as
    // a pass per axis, with a third of the indirect loads).
    float axis_lo[3], axis_scale[3];
    bool splittable[3];
    for (int axis = 0; axis < 3; ++axis) {
      axis_lo[axis] = centers.lo[axis];
      const float extent = centers.hi[axis] - axis_lo[axis];
      splittable[axis] = extent > 0.0f;
      axis_scale[axis] = splittable[axis] ? static_cast<float>(kBins) / extent : 0.0f;
    }
    std::array<std::array<Aabb, kBins>, 3> bins{};
    std::array<std::array<std::uint32_t, kBins>, 3> bin_counts{};
    for (std::uint32_t i = first; i < first + count; ++i) {
      const std::uint32_t o = order_[i];
      const glm::vec3& c = centers_[o];
      const Aabb& b_box = boxes_[o];
      for (int axis = 0; axis < 3; ++axis) {
        if (!splittable[axis]) continue;
        const int b = std::min(kBins - 1, static_cast<int>((c[axis] - axis_lo[axis]) * axis_scale[axis]));
        bins[static_cast<std::size_t>(axis)][static_cast<std::size_t>(b)].grow(b_box);
        ++bin_counts[static_cast<std::size_t>(axis)][static_cast<std::size_t>(b)];
      }
    }
    for (int axis = 0; axis < 3; ++axis) {
      if (!splittable[axis]) continue;
      const std::array<Aabb, kBins>& bin_box = bins[static_cast<std::size_t>(axis)];
      const std::array<std::uint32_t, kBins>& bin_count = bin_counts[static_cast<std::size_t>(axis)];
      // Sweep from the right, then from the left, costing each of the kBins - 1 planes.
      std::array<float, kBins> right_cost{};
      Aabb acc;
      std::uint32_t n = 0;
      for (int b = kBins - 1; b > 0; --b) {
        acc.grow(bin_box[b]);
        n += bin_count[b];
        right_cost[b] = acc.half_area() * leaf_cost(n);
      }
      acc = Aabb{};
      n = 0;
      for (int b = 0; b < kBins - 1; ++b) {
        acc.grow(bin_box[b]);
        n += bin_count[b];
        if (n == 0 || n == count) continue;
        const float cost =
            kTraversalCost + (acc.half_area() * leaf_cost(n) + right_cost[b + 1]) / std::max(parent_area, 1e-30f);
        if (cost < best_cost) {
          best_cost = cost;
          best_axis = axis;
          best_bin = b;
        }
      }
    }
    if (best_axis < 0) return 0;
    const float lo = centers.lo[best_axis];
    const float scale = static_cast<float>(kBins) / (centers.hi[best_axis] - lo);
    const auto it = std::partition(order_.begin() + first, order_.begin() + first + count, [&](std::uint32_t o) {
      return std::min(kBins - 1, static_cast<int>((centers_[o][best_axis] - lo) * scale)) <= best_bin;
    });
    return static_cast<std::uint32_t>(it - order_.begin());
  }

  static std::uint32_t leaf_code(const BinaryNode& n) {
    return kLeafBit | (n.count << kCountShift) | n.first;
  }

  // Emits the 4-wide node for binary inner node `b` (its children and
  // grandchildren pulled up, largest first) and returns its index.
  // `level` is the new node's depth (the root's is 1), recorded in out.depth.
  std::uint32_t collapse(int b, Bvh4& out, int level) {
    out.depth = std::max(out.depth, level);
    std::array<int, 4> kids{};
    int n = 0;
    if (nodes_[b].leaf()) {
      kids[n++] = b;  // a one-leaf root
    } else {
      kids[n++] = nodes_[b].left;
      kids[n++] = nodes_[b].right;
      while (n < 4) {
        int pick = -1;
        float area = -1.0f;
        for (int i = 0; i < n; ++i) {
          const BinaryNode& k = nodes_[kids[i]];
          if (!k.leaf() && k.box.half_area() > area) {
            area = k.box.half_area();
            pick = i;
          }
        }
        if (pick < 0) break;
        const int open = kids[pick];
        kids[pick] = nodes_[open].left;
        kids[n++] = nodes_[open].right;
      }
    }
    const auto self = static_cast<std::uint32_t>(out.nodes.size());
    out.nodes.emplace_back();
    for (int i = 0; i < 4; ++i) {
      Aabb box;  // empty for unused slots
      std::uint32_t code = 0;
      if (i < n) {
        const BinaryNode& k = nodes_[kids[i]];
        box = k.box;
        code = k.leaf() ? leaf_code(k) : collapse(kids[i], out, level + 1);
      }
      Bvh4Node& node = out.nodes[self];  // collapse() may have reallocated
      for (int axis = 0; axis < 3; ++axis) {
        node.bounds[axis * 2][i] = box.lo[axis];
        node.bounds[axis * 2 + 1][i] = box.hi[axis];
      }
      node.child[i] = code;
    }
    return self;
  }

  // The cost of testing n primitives in a leaf.
  [[nodiscard]] float leaf_cost(std::uint32_t n) const {
    return kPrimitiveCost * static_cast<float>((n + lanes_ - 1) / lanes_);
  }

  std::span<const Aabb> boxes_;
  std::uint32_t lanes_;
  std::vector<glm::vec3> centers_;
  std::vector<std::uint32_t> order_;
  std::vector<BinaryNode> nodes_;
};

}  // namespace

Bvh4 Bvh4::build(std::span<const Aabb> boxes, int lanes) { return Builder(boxes, std::max(1, lanes)).run(); }

}  // namespace rt
