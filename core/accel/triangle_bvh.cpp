#include "core/accel/triangle_bvh.h"

#include <algorithm>
#include <atomic>
#include <cassert>
#include <span>
#include <thread>
#include <cmath>
#include <memory>
#include <utility>

#include <glm/geometric.hpp>

namespace rt {

bool triangle_has_area(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) {
  const glm::vec3 n = glm::cross(b - a, c - a);
  const float len2 = glm::dot(n, n);
  return std::isfinite(len2) && len2 > 0.0f && std::isfinite(a.x + a.y + a.z + b.x + b.y + b.z + c.x + c.y + c.z);
}

namespace {

// Leaves are tested four triangles at a time (single rays), so the SAH
// costs a leaf by its groups of four.
constexpr int kLeafLanes = 4;

// Cuts refs in place into 4 quarters by two rounds of median splits on the
// centres' longest axis (std::nth_element, ties by index: the same cut for
// the same input), the second round's two splits on two threads when there
// are: they touch disjoint ranges, so the cut is the same for any count.
void quarter_split(std::span<BuildRef> refs, std::size_t cut[5], unsigned threads) {
  auto split = [&](std::size_t lo, std::size_t hi) {
    Aabb c;
    for (std::size_t i = lo; i < hi; ++i) c.grow(glm::vec3{refs[i].center(0), refs[i].center(1), refs[i].center(2)});
    const glm::vec3 e = c.hi - c.lo;
    const int axis = e.x >= e.y && e.x >= e.z ? 0 : (e.y >= e.z ? 1 : 2);
    const std::size_t mid = lo + (hi - lo) / 2;
    std::nth_element(refs.begin() + static_cast<std::ptrdiff_t>(lo), refs.begin() + static_cast<std::ptrdiff_t>(mid),
                     refs.begin() + static_cast<std::ptrdiff_t>(hi), [axis](const BuildRef& a, const BuildRef& b) {
                       const float ca = a.center(axis), cb = b.center(axis);
                       return ca < cb || (ca == cb && a.index < b.index);
                     });
    return mid;
  };
  cut[0] = 0;
  cut[4] = refs.size();
  cut[2] = split(0, refs.size());
  if (threads > 1) {
    std::thread left([&] { cut[1] = split(0, cut[2]); });
    cut[3] = split(cut[2], refs.size());
    left.join();
  } else {
    cut[1] = split(0, cut[2]);
    cut[3] = split(cut[2], refs.size());
  }
}

}  // namespace

// Past kParallelMin triangles: four subtrees over the quarters of
// quarter_split, built on up to four threads, under one root node (the
// same tree for any thread count; the top two levels are median splits
// rather than SAH ones, which for a mesh of many small triangles costs
// little). Smaller meshes: one SAH build. `threads` >= 1.
Bvh4 TriangleBvh::build_tree(std::span<BuildRef> refs, unsigned threads) {
  if (refs.size() < kParallelMin) return Bvh4::build(refs, kLeafLanes);
  threads = std::min(4u, threads);
  std::size_t cut[5];
  quarter_split(refs, cut, threads);
  Bvh4 part[4];
  Aabb part_box[4];
  auto build_part = [&](int q) {
    const std::span<BuildRef> sub = refs.subspan(cut[q], cut[q + 1] - cut[q]);
    for (const BuildRef& r : sub) part_box[q].grow(r.box());
    part[q] = Bvh4::build(sub, kLeafLanes);
  };
  {
    std::vector<std::thread> pool;
    std::atomic<int> next{0};
    auto work = [&] {
      for (int q = next++; q < 4; q = next++) build_part(q);
    };
    for (unsigned t = 1; t < threads; ++t) pool.emplace_back(work);
    work();
    for (std::thread& t : pool) t.join();
  }
  Bvh4 out;
  std::size_t nodes = 1;
  for (const Bvh4& p : part) nodes += p.nodes.size();
  out.nodes.reserve(nodes);
  out.nodes.emplace_back();
  for (int q = 0; q < 4; ++q) {
    const auto node_base = static_cast<std::uint32_t>(out.nodes.size());
    const auto slot_base = static_cast<std::uint32_t>(cut[q]);
    for (Bvh4Node n : part[q].nodes) {
      for (std::uint32_t& code : n.child) {
        if (code == 0) continue;  // an unused slot (no child is node 0 of a part)
        code = (code & kLeafBit) != 0 ? code + slot_base : code + node_base;
      }
      out.nodes.push_back(n);
    }
    for (int a = 0; a < 3; ++a) {
      out.nodes[0].bounds[a * 2][q] = part_box[q].lo[a];
      out.nodes[0].bounds[a * 2 + 1][q] = part_box[q].hi[a];
    }
    out.nodes[0].child[q] = node_base;
    out.depth = std::max(out.depth, part[q].depth + 1);
  }
  return out;
}

TriangleBvh::TriangleBvh(const glm::vec3* positions, std::size_t position_count, const std::uint32_t* indices,
                         std::size_t triangle_count, Layout layout, unsigned threads)
    : positions_(positions) {
  threads = std::max(1u, threads);
  const KeptRefs kept = kept_refs(positions, position_count, indices, triangle_count, threads);
  bounds_ = kept.bounds;
  const std::span<BuildRef> refs(kept.store.get(), kept.count);
  tree_ = build_tree(refs, threads);
  assert(tree_.stack_needed() <= kTraversalStack);
  if (layout == Layout::automatic) layout = refs.size() <= kCopyLimit ? Layout::copied : Layout::indexed;
  if (layout == Layout::indexed) {
    index_leaves(refs, indices);
  } else {
    copy_leaves(refs, positions, indices);
  }
  tree_.nodes.shrink_to_fit();
}

// The boxes of the kept triangles in mesh order, indexed by triangle, in two
// halves on two threads when there are (each half compacted at its own
// start, then the second moved down behind the first: the same array for
// any thread count). No value-initialisation: every kept slot is written,
// and the pages are first touched by the thread that fills them.
TriangleBvh::KeptRefs TriangleBvh::kept_refs(const glm::vec3* positions, std::size_t position_count,
                                             const std::uint32_t* indices, std::size_t triangle_count,
                                             unsigned threads) {
  KeptRefs out;
  out.store.reset(new BuildRef[triangle_count]);
  BuildRef* const store = out.store.get();
  const std::size_t half = triangle_count / 2;
  std::size_t kept[2] = {0, 0};
  Aabb half_bounds[2];
  auto fill = [&](int h) {
    const std::size_t begin = h == 0 ? 0 : half, end = h == 0 ? half : triangle_count;
    std::size_t n = begin;
    for (std::size_t i = begin; i < end; ++i) {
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
      half_bounds[h].grow(box);
      store[n++] = BuildRef::of(box, static_cast<std::uint32_t>(i));
    }
    kept[h] = n - begin;
  };
  if (triangle_count >= kParallelMin && threads > 1) {
    std::thread second(fill, 1);
    fill(0);
    second.join();
  } else {
    fill(0);
    fill(1);
  }
  if (kept[0] < half) std::copy(store + half, store + half + kept[1], store + kept[0]);
  out.count = kept[0] + kept[1];
  // Growing by the first half's box then the second's keeps the bounds the
  // one pass in order would (on ties, min/max keep the earlier value).
  out.bounds.grow(half_bounds[0]);
  out.bounds.grow(half_bounds[1]);
  return out;
}

void TriangleBvh::index_leaves(std::span<const BuildRef> refs, const std::uint32_t* indices) {
  records_.resize(refs.size());
  for (std::size_t slot = 0; slot < refs.size(); ++slot) {
    const std::uint32_t t = refs[slot].index;
    records_[slot] = TriangleRecord{{indices[3 * t], indices[3 * t + 1], indices[3 * t + 2]}, t};
  }
}

// Each leaf placed so that it spans as few blocks as it can (a leaf of up to
// four in one block, a larger one from a block's start): one kernel call a
// block. Unused lanes keep all-zero vertices (zero area, never hit; the
// leaf's lane mask drops them anyway). The leaf codes are rewritten to name
// their new first slot.
void TriangleBvh::copy_leaves(std::span<const BuildRef> refs, const glm::vec3* positions,
                              const std::uint32_t* indices) {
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
      const std::uint32_t t = refs[first + i].index;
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

std::size_t TriangleBvh::bytes() const {
  return tree_.nodes.capacity() * sizeof(Bvh4Node) + records_.capacity() * sizeof(TriangleRecord) +
         blocks_.capacity() * sizeof(TriangleBlock);
}

}  // namespace rt
