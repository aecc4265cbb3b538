#include "core/accel/bvh.h"

#include <algorithm>
#include <array>
#include <cstddef>
#include <limits>

#include <xmmintrin.h>
#include <emmintrin.h>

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

// SSE views of a BuildRef's box: lanes x, y, z and a zeroed fourth lane.
// min/max keep the operand order of Aabb::grow (glm::min(a, b) is
// b < a ? b : a, as _mm_min_ps(b, a)), so the bounds are its floats.
inline __m128 ref_lo(const BuildRef& r) {
  return _mm_and_ps(_mm_load_ps(r.lo), _mm_castsi128_ps(_mm_set_epi32(0, -1, -1, -1)));
}
inline __m128 ref_hi(const BuildRef& r) { return _mm_load_ps(r.hi); }  // spare == 0
inline Aabb to_aabb(__m128 lo, __m128 hi) {
  alignas(16) float l[4], h[4];
  _mm_store_ps(l, lo);
  _mm_store_ps(h, hi);
  return Aabb{{l[0], l[1], l[2]}, {h[0], h[1], h[2]}};
}

// out[b] = Aabb::half_area() of the box whose hi - lo is extent[b] (lanes
// x, y, z), four at a time: the same products and sums in the same order,
// and 0 where an extent is negative or NaN (an empty box).
inline void half_areas(const __m128 (&extent)[kBins], float* out) {
  static_assert(kBins % 4 == 0);
  const __m128 zero = _mm_setzero_ps();
  for (int g = 0; g < kBins; g += 4) {
    __m128 x = extent[g], y = extent[g + 1], z = extent[g + 2], w = extent[g + 3];
    _MM_TRANSPOSE4_PS(x, y, z, w);
    const __m128 area = _mm_add_ps(_mm_add_ps(_mm_mul_ps(x, y), _mm_mul_ps(y, z)), _mm_mul_ps(z, x));
    const __m128 ok = _mm_and_ps(_mm_and_ps(_mm_cmpge_ps(x, zero), _mm_cmpge_ps(y, zero)), _mm_cmpge_ps(z, zero));
    _mm_storeu_ps(out + g, _mm_and_ps(area, ok));
  }
}

class Builder {
 public:
  Builder(std::span<BuildRef> refs, int lanes) : refs_(refs), lanes_(static_cast<std::uint32_t>(lanes)) {
    while ((1u << lanes_shift_) < lanes_) ++lanes_shift_;
    if ((1u << lanes_shift_) != lanes_) lanes_shift_ = -1;
    nodes_.reserve(2 * refs.size());
  }

  Bvh4 run() {
    Bvh4 out;
    if (refs_.empty()) return out;
    build(0, static_cast<std::uint32_t>(refs_.size()), 0);
    out.nodes.reserve(nodes_.size() / 2 + 1);
    collapse(0, out, 1);
    return out;
  }

 private:
  int make_leaf(const Aabb& box, std::uint32_t first, std::uint32_t count) {
    nodes_.push_back(BinaryNode{box, -1, -1, first, count});
    return static_cast<int>(nodes_.size() - 1);
  }

  // Builds the subtree of refs_[first, first + count) and returns its index.
  int build(std::uint32_t first, std::uint32_t count, int depth) {
    const __m128 inf = _mm_set1_ps(std::numeric_limits<float>::infinity());
    const __m128 half = _mm_set1_ps(0.5f);
    __m128 box_lo = inf, box_hi = _mm_sub_ps(_mm_setzero_ps(), inf), c_lo = box_lo, c_hi = box_hi;
    for (std::uint32_t i = first; i < first + count; ++i) {
      const __m128 lo = ref_lo(refs_[i]), hi = ref_hi(refs_[i]);
      const __m128 c = _mm_mul_ps(_mm_add_ps(lo, hi), half);
      box_lo = _mm_min_ps(lo, box_lo);
      box_hi = _mm_max_ps(hi, box_hi);
      c_lo = _mm_min_ps(c, c_lo);
      c_hi = _mm_max_ps(c, c_hi);
    }
    const Aabb box = to_aabb(box_lo, box_hi), centers = to_aabb(c_lo, c_hi);
    if (count == 1) return make_leaf(box, first, count);

    std::uint32_t mid = 0;
    if (depth < kMaxDepth) mid = sah_split(box, centers, first, count);
    if (mid == 0) {
      // No split pays off (or none exists): a leaf if it fits, else the median.
      if (count <= kMaxLeafSize && depth < kMaxDepth) return make_leaf(box, first, count);
      const glm::vec3 e = centers.hi - centers.lo;
      const int axis = e.x >= e.y && e.x >= e.z ? 0 : (e.y >= e.z ? 1 : 2);
      mid = first + count / 2;
      std::nth_element(refs_.begin() + first, refs_.begin() + mid, refs_.begin() + first + count,
                       [&](const BuildRef& a, const BuildRef& b) { return a.center(axis) < b.center(axis); });
    }
    const int self = static_cast<int>(nodes_.size());
    nodes_.push_back(BinaryNode{box, -1, -1, first, count});
    const int l = build(first, mid - first, depth + 1);
    const int r = build(mid, first + count - mid, depth + 1);
    nodes_[self].left = l;
    nodes_[self].right = r;
    return self;
  }

  // Each axis's bins of one node's primitives: a bin's box (SSE lanes x, y,
  // z) and how many centres fall in it. The bins are min/max and counts: the
  // same whatever order the primitives are binned in.
  struct AxisBins {
    __m128 lo[3][kBins], hi[3][kBins];
    std::uint32_t count[3][kBins];

    void clear() {
      const __m128 inf = _mm_set1_ps(std::numeric_limits<float>::infinity());
      const __m128 minus_inf = _mm_sub_ps(_mm_setzero_ps(), inf);
      for (int axis = 0; axis < 3; ++axis) {
        for (int b = 0; b < kBins; ++b) {
          lo[axis][b] = inf;
          hi[axis][b] = minus_inf;
          count[axis][b] = 0;
        }
      }
    }
  };

  // Where a centre falls on each axis: bin (c - lo) * scale, capped at the
  // last (lanes x, y, z; the fourth is 0). An axis whose centres all share
  // one coordinate cannot be split: its scale is 0, so every centre bins
  // into bin 0.
  struct BinMap {
    __m128 lo, scale;
    bool splittable[3];
  };

  static BinMap bin_map(const Aabb& centers) {
    alignas(16) float axis_lo[4] = {}, axis_scale[4] = {};
    BinMap map{};
    for (int axis = 0; axis < 3; ++axis) {
      axis_lo[axis] = centers.lo[axis];
      const float extent = centers.hi[axis] - axis_lo[axis];
      map.splittable[axis] = extent > 0.0f;
      axis_scale[axis] = map.splittable[axis] ? static_cast<float>(kBins) / extent : 0.0f;
    }
    map.lo = _mm_load_ps(axis_lo);
    map.scale = _mm_load_ps(axis_scale);
    return map;
  }

  // Bins refs_[first, first + count) on all three axes in one pass. Two sets
  // of bins, for even and odd primitives, merged at the end: neighbours in
  // the array often fall into the same bins, and with one set each min/max
  // would wait for the store of the one before. (The merge can only change
  // which of -0 and +0 a bound keeps, which changes no area.) Small nodes use
  // one set: their merge would cost more.
  void bin_refs(const BinMap& map, std::uint32_t first, std::uint32_t count, AxisBins& bins) const {
    const bool two_sets = count >= 32;
    AxisBins odd;
    bins.clear();
    if (two_sets) odd.clear();
    const __m128 half = _mm_set1_ps(0.5f), last_bin = _mm_set1_ps(static_cast<float>(kBins - 1));
    auto bin_one = [&](const BuildRef& r, AxisBins& set) {
      const __m128 lo = ref_lo(r), hi = ref_hi(r);
      const __m128 c = _mm_mul_ps(_mm_add_ps(lo, hi), half);
      // The bin of static_cast<int>((c - lo) * scale) capped at the last:
      // capping before the truncation gives the same bin (and maps a NaN to
      // the last bin rather than out of range).
      const __m128 f = _mm_max_ps(_mm_min_ps(_mm_mul_ps(_mm_sub_ps(c, map.lo), map.scale), last_bin), _mm_setzero_ps());
      alignas(16) std::int32_t bin[4];
      _mm_store_si128(reinterpret_cast<__m128i*>(bin), _mm_cvttps_epi32(f));
      for (int axis = 0; axis < 3; ++axis) {
        const int b = bin[axis];
        set.lo[axis][b] = _mm_min_ps(lo, set.lo[axis][b]);
        set.hi[axis][b] = _mm_max_ps(hi, set.hi[axis][b]);
        ++set.count[axis][b];
      }
    };
    std::uint32_t i = first;
    const std::uint32_t end = first + count;
    if (two_sets) {
      for (; i + 1 < end; i += 2) {
        bin_one(refs_[i], bins);
        bin_one(refs_[i + 1], odd);
      }
    }
    for (; i < end; ++i) bin_one(refs_[i], bins);
    if (!two_sets) return;
    for (int axis = 0; axis < 3; ++axis) {
      for (int b = 0; b < kBins; ++b) {
        bins.lo[axis][b] = _mm_min_ps(odd.lo[axis][b], bins.lo[axis][b]);
        bins.hi[axis][b] = _mm_max_ps(odd.hi[axis][b], bins.hi[axis][b]);
        bins.count[axis][b] += odd.count[axis][b];
      }
    }
  }

  // The SAH cost of the plane after bin b of `axis`, cost[b] for b <
  // kBins - 1 (relative to one node test; area_scale is the parent's half
  // area), and left_n[b], the primitives left of it. The boxes grow in the
  // order of Aabb::grow over the bins, so the areas are those of
  // half_area() on the same boxes; the costs are computed four at a time,
  // the same operations in the same order as one at a time.
  void plane_costs(const AxisBins& bins, int axis, float area_scale, float (&cost)[kBins],
                   std::uint32_t (&left_n)[kBins]) const {
    const __m128 inf = _mm_set1_ps(std::numeric_limits<float>::infinity());
    const __m128 minus_inf = _mm_sub_ps(_mm_setzero_ps(), inf);
    // left_*[b]: bins 0..b; right_*[b]: bins b..kBins-1.
    alignas(16) float left_area[kBins], right_area[kBins + 1];
    alignas(16) std::uint32_t right_n[kBins];
    __m128 extent[kBins];
    __m128 acc_lo = inf, acc_hi = minus_inf;
    std::uint32_t n = 0;
    for (int b = 0; b < kBins; ++b) {
      acc_lo = _mm_min_ps(bins.lo[axis][b], acc_lo);
      acc_hi = _mm_max_ps(bins.hi[axis][b], acc_hi);
      extent[b] = _mm_sub_ps(acc_hi, acc_lo);
      left_n[b] = n += bins.count[axis][b];
    }
    half_areas(extent, left_area);
    acc_lo = inf;
    acc_hi = minus_inf;
    n = 0;
    for (int b = kBins - 1; b >= 0; --b) {
      acc_lo = _mm_min_ps(bins.lo[axis][b], acc_lo);
      acc_hi = _mm_max_ps(bins.hi[axis][b], acc_hi);
      extent[b] = _mm_sub_ps(acc_hi, acc_lo);
      right_n[b] = n += bins.count[axis][b];
    }
    half_areas(extent, right_area);
    alignas(16) float left_leaf[kBins], right_leaf[kBins + 1];
    leaf_costs(left_n, left_leaf);
    leaf_costs(right_n, right_leaf);
    right_leaf[kBins] = 0.0f;
    right_area[kBins] = 0.0f;
    const __m128 traversal = _mm_set1_ps(kTraversalCost), scale = _mm_set1_ps(area_scale);
    for (int b = 0; b < kBins; b += 4) {
      const __m128 left = _mm_mul_ps(_mm_load_ps(left_area + b), _mm_load_ps(left_leaf + b));
      const __m128 right = _mm_mul_ps(_mm_loadu_ps(right_area + b + 1), _mm_loadu_ps(right_leaf + b + 1));
      _mm_store_ps(cost + b, _mm_add_ps(traversal, _mm_div_ps(_mm_add_ps(left, right), scale)));
    }
  }

  // out[b] = leaf_cost(n[b]) for every bin (16-byte aligned arrays).
  void leaf_costs(const std::uint32_t (&n)[kBins], float* out) const {
    if (lanes_shift_ < 0) {
      for (int b = 0; b < kBins; ++b) out[b] = leaf_cost(n[b]);
      return;
    }
    // leaf_cost() four at a time: the same groups (counts < 2^31, so the
    // signed conversion is the unsigned one) times the same factor.
    const __m128i round_up = _mm_set1_epi32(static_cast<int>(lanes_ - 1));
    const __m128i shift = _mm_cvtsi32_si128(lanes_shift_);
    const __m128 per_group = _mm_set1_ps(kPrimitiveCost);
    for (int b = 0; b < kBins; b += 4) {
      const __m128i c = _mm_load_si128(reinterpret_cast<const __m128i*>(n + b));
      _mm_store_ps(out + b, _mm_mul_ps(per_group, _mm_cvtepi32_ps(_mm_srl_epi32(_mm_add_epi32(c, round_up), shift))));
    }
  }

  // Partitions by the cheapest binned SAH plane and returns the start of the
  // right half, or 0 when a leaf is cheaper or the centres cannot be split.
  std::uint32_t sah_split(const Aabb& box, const Aabb& centers, std::uint32_t first, std::uint32_t count) {
    float best_cost = leaf_cost(count);
    int best_axis = -1, best_bin = 0;
    const BinMap map = bin_map(centers);
    AxisBins bins;
    bin_refs(map, first, count, bins);
    const float area_scale = std::max(box.half_area(), 1e-30f);
    for (int axis = 0; axis < 3; ++axis) {
      if (!map.splittable[axis]) continue;
      alignas(16) float cost[kBins];
      alignas(16) std::uint32_t left_n[kBins];
      plane_costs(bins, axis, area_scale, cost, left_n);
      // The cheapest plane in plane order (the first of equal costs).
      for (int b = 0; b < kBins - 1; ++b) {
        if (left_n[b] == 0 || left_n[b] == count) continue;
        if (cost[b] < best_cost) {
          best_cost = cost[b];
          best_axis = axis;
          best_bin = b;
        }
      }
    }
    if (best_axis < 0) return 0;
    const float lo = centers.lo[best_axis];
    const float scale = static_cast<float>(kBins) / (centers.hi[best_axis] - lo);
    const auto it = std::partition(refs_.begin() + first, refs_.begin() + first + count, [&](const BuildRef& r) {
      return std::min(kBins - 1, static_cast<int>((r.center(best_axis) - lo) * scale)) <= best_bin;
    });
    return static_cast<std::uint32_t>(it - refs_.begin());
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
    // A shift for the usual power-of-two lanes: the sweep calls this ~90
    // times a node, and a division by a runtime value is slow.
    const std::uint32_t groups = lanes_shift_ >= 0 ? (n + lanes_ - 1) >> lanes_shift_ : (n + lanes_ - 1) / lanes_;
    return kPrimitiveCost * static_cast<float>(groups);
  }

  std::span<BuildRef> refs_;
  std::uint32_t lanes_;
  int lanes_shift_ = 0;  // lanes_ == 1 << lanes_shift_, or -1 if lanes_ is no power of two
  std::vector<BinaryNode> nodes_;
};

}  // namespace

Bvh4 Bvh4::build(std::span<const Aabb> boxes, int lanes) {
  std::vector<BuildRef> refs(boxes.size());
  for (std::size_t i = 0; i < boxes.size(); ++i) refs[i] = BuildRef::of(boxes[i], static_cast<std::uint32_t>(i));
  Bvh4 out = build(refs, lanes);
  out.order.resize(refs.size());
  for (std::size_t i = 0; i < refs.size(); ++i) out.order[i] = refs[i].index;
  return out;
}

Bvh4 Bvh4::build(std::span<BuildRef> refs, int lanes) { return Builder(refs, std::max(1, lanes)).run(); }

}  // namespace rt
