#pragma once
// The triangle BVHs' traversals of a Bvh4Node tree, written once and used
// for both levels (the instances' tree, each mesh's tree): a leaf handler
// decides what a leaf holds. Nearest-hit traversals read the best t through
// a reference after every leaf, so a handler that finds a nearer hit
// narrows the rest of the walk. Single-ray ones test a node's four children
// at once (BoxRay, SSE); packet ones test one child for every ray lane
// (lane type V of core/simd/lanes.h; F8 is instantiated in world_avx2.cpp only).
// Every box test scales the exit distance by kBoxSlack, so the walk is
// conservative and the answer does not depend on the order of visits.
// The analytic object tree (core/accel/analytic_objects_queries.cpp, world_avx2.cpp) walks
// with the same functions and Slack = false: its exact slab test, and a
// popped subtree kept while its entry is within best_t itself.

#include <immintrin.h>

#include <bit>
#include <cassert>
#include <cstdint>

#include "core/accel/box_ray.h"
#include "core/accel/bvh.h"
#include "core/accel/slab.h"

namespace rt::traverse {

// What the single-ray walks prefetch of a child they will visit later,
// prefetch(nodes, code): by default an inner node's first cache line (the
// triangle BVHs); a caller may pass its own (the object tree also fetches
// its leaves).
struct PrefetchNode {
  [[gnu::always_inline]] void operator()(const Bvh4Node* nodes, std::uint32_t code) const {
    if ((code & kLeafBit) == 0) _mm_prefetch(reinterpret_cast<const char*>(&nodes[code]), _MM_HINT_T0);
  }
};
struct NoPrefetch {
  [[gnu::always_inline]] void operator()(const Bvh4Node*, std::uint32_t) const {}
};

// The bound a popped subtree's entry distance is compared with.
template <bool Slack>
[[gnu::always_inline]] inline float pop_bound(float best_t) {
  if constexpr (Slack) {
    return best_t * kBoxSlack;
  } else {
    return best_t;
  }
}

// leaf(code) for every leaf code whose box the ray meets within
// [t_min, best_t], nearest child first; prefetch(nodes, code) for every
// child of a node whose box test lets two or more through.
template <bool Slack = true, class Leaf, class Prefetch = PrefetchNode>
[[gnu::always_inline]] inline void nearest1(const Bvh4Node* nodes, const BoxRay& ray, float t_min, const float& best_t,
                                            Leaf&& leaf, Prefetch&& prefetch = {}) {
  struct Entry {
    std::uint32_t code;
    float t_near;
  };
  Entry stack[kTraversalStack];
  int sp = 0;
  const __m128 t_min4 = _mm_set1_ps(t_min);
  std::uint32_t code = 0;
  for (;;) {
    if ((code & kLeafBit) != 0) {
      leaf(code);
    } else {
      const Bvh4Node& node = nodes[code];
      __m128 t_near4;
      int mask = ray.test_children<Slack>(node, t_min4, _mm_set1_ps(best_t), t_near4);
      if (mask != 0) {
        if ((mask & (mask - 1)) == 0) {
          code = node.child[std::countr_zero(static_cast<unsigned>(mask))];
          continue;
        }
        alignas(16) float t_near[4];
        _mm_store_ps(t_near, t_near4);
        Entry hits[4];
        int n = 0;
        while (mask != 0) {
          const int i = std::countr_zero(static_cast<unsigned>(mask));
          mask &= mask - 1;
          const Entry e{node.child[i], t_near[i]};
          prefetch(nodes, e.code);
          int j = n++;
          while (j > 0 && hits[j - 1].t_near < e.t_near) {
            hits[j] = hits[j - 1];
            --j;
          }
          hits[j] = e;
        }
        assert(sp + n - 1 <= kTraversalStack);
        for (int i = 0; i < n - 1; ++i) stack[sp++] = hits[i];
        code = hits[n - 1].code;
        continue;
      }
    }
    bool found = false;
    while (sp > 0) {
      const Entry& e = stack[--sp];
      if (e.t_near <= pop_bound<Slack>(best_t)) {
        code = e.code;
        found = true;
        break;
      }
    }
    if (!found) return;
  }
}

// Whether leaf(code) returns true for a leaf whose box the ray meets within
// [0, t_max] (stops at the first); prefetch(nodes, code) for every child
// pushed.
template <bool Slack = true, class Leaf, class Prefetch = NoPrefetch>
[[gnu::always_inline]] inline bool any1(const Bvh4Node* nodes, const BoxRay& ray, float t_max, Leaf&& leaf,
                                        Prefetch&& prefetch = {}) {
  std::uint32_t stack[kTraversalStack];
  int sp = 0;
  stack[sp++] = 0;
  const __m128 t_min4 = _mm_setzero_ps(), t_max4 = _mm_set1_ps(t_max);
  while (sp > 0) {
    const std::uint32_t code = stack[--sp];
    if ((code & kLeafBit) != 0) {
      if (leaf(code)) return true;
      continue;
    }
    const Bvh4Node& node = nodes[code];
    __m128 t_near4;
    int mask = ray.test_children<Slack>(node, t_min4, t_max4, t_near4);
    while (mask != 0) {
      const int i = std::countr_zero(static_cast<unsigned>(mask));
      mask &= mask - 1;
      assert(sp < kTraversalStack);
      stack[sp++] = node.child[i];
      prefetch(nodes, node.child[i]);
    }
  }
  return false;
}

// A packet's rays for the slab tests: origins and clamped reciprocal
// directions (lanes::clamped_reciprocal, as BoxRay has them).
template <class V>
struct BoxLanes {
  V o[3], inv[3];
};

// The lanes of `active` that meet child c's box within [t_min, t_max],
// and their entry distances (BoxRay::test_children<true>'s arithmetic per lane, or
// test's without Slack: slab_child of core/accel/slab.h).
template <bool Slack = true, class V>
[[gnu::always_inline]] inline V child_hit(const Bvh4Node& node, int c, const BoxLanes<V>& r, V t_min, V t_max,
                                          V& t_near) {
  return slab_child<Slack>(node, c, r.o, r.inv, t_min, t_max, t_near);
}

// Both cache lines of inner child `code` (a leaf code: nothing), fetched
// while the packet walk tests its siblings.
[[gnu::always_inline]] inline void prefetch_node(const Bvh4Node* nodes, std::uint32_t code) {
  if ((code & kLeafBit) != 0) return;
  const char* p = reinterpret_cast<const char*>(&nodes[code]);
  _mm_prefetch(p, _MM_HINT_T0);
  _mm_prefetch(p + 64, _MM_HINT_T0);
}

// leaf(code, lanes) for every leaf, with the lanes of `active` that meet
// its box within [0, best_t] of each lane.
template <bool Slack = true, class V, class Leaf>
[[gnu::always_inline]] inline void nearest_n(const Bvh4Node* nodes, const BoxLanes<V>& r, V active, const V& best_t,
                                             Leaf&& leaf) {
  // The entry being visited stays in registers (the nearest child goes on
  // directly, the others onto the stack), and entries are moved member by
  // member: a whole-struct copy is done in 16-byte pieces, and the 32-byte
  // load of a lane vector right after them misses store forwarding.
  struct Entry {
    V t_near, active;
    std::uint32_t code;
  };
  Entry stack[kTraversalStack];
  int sp = 0;
  const V zero = V::zero();
  V cur_near = zero, cur_active = active;
  std::uint32_t code = 0;
  for (;;) {
    V bound = best_t;
    if constexpr (Slack) bound = bound * V::splat(kBoxSlack);
    const V live = cur_active & le(cur_near, bound);
    if (movemask(live) != 0) {
      if ((code & kLeafBit) != 0) {
        leaf(code, live);
      } else {
        const Bvh4Node& node = nodes[code];
        V kid_near[4], kid_hit[4];
        std::uint32_t kid_code[4];
        float key[4];
        int nk = 0;
        for (int c = 0; c < 4 && node.child[c] != 0; ++c) {  // unused slots (code 0) come last
          V t_near;
          const V hit = child_hit<Slack>(node, c, r, zero, best_t, t_near) & live;
          const int m = movemask(hit);
          if (m == 0) continue;
          alignas(32) float near[V::kWidth];
          store(near, t_near);
          const float d = near[std::countr_zero(static_cast<unsigned>(m))];  // first live lane's entry
          int j = nk++;
          while (j > 0 && key[j - 1] < d) {
            kid_near[j] = kid_near[j - 1];
            kid_hit[j] = kid_hit[j - 1];
            kid_code[j] = kid_code[j - 1];
            key[j] = key[j - 1];
            --j;
          }
          kid_near[j] = t_near;
          kid_hit[j] = hit;
          kid_code[j] = node.child[c];
          key[j] = d;
          prefetch_node(nodes, node.child[c]);
        }
        if (nk > 0) {
          assert(sp + nk - 1 <= kTraversalStack);
          for (int i = 0; i < nk - 1; ++i) {
            stack[sp].t_near = kid_near[i];
            stack[sp].active = kid_hit[i];
            stack[sp].code = kid_code[i];
            ++sp;
          }
          cur_near = kid_near[nk - 1];
          cur_active = kid_hit[nk - 1];
          code = kid_code[nk - 1];
          continue;
        }
      }
    }
    if (sp == 0) return;
    --sp;
    cur_near = stack[sp].t_near;
    cur_active = stack[sp].active;
    code = stack[sp].code;
  }
}

// leaf(code, lanes) for every leaf with the lanes of `active` not yet in
// `blocked` that meet its box within [0, t_max]; the handler ORs lanes into
// `blocked`; stops when every lane of `all` is blocked.
template <bool Slack = true, class V, class Leaf>
[[gnu::always_inline]] inline void any_n(const Bvh4Node* nodes, const BoxLanes<V>& r, V active, V t_max, int all,
                                         int& blocked, Leaf&& leaf) {
  // As nearest_n: the visited entry in registers, moves member by member.
  struct Entry {
    V active;
    std::uint32_t code;
  };
  Entry stack[kTraversalStack];
  int sp = 0;
  const V zero = V::zero();
  V cur_active = active;
  std::uint32_t code = 0;
  for (;;) {
    const V live = andnot(V::from_mask(blocked), cur_active);
    if (movemask(live) != 0) {
      if ((code & kLeafBit) != 0) {
        leaf(code, live);
        if ((blocked & all) == all) return;
      } else {
        const Bvh4Node& node = nodes[code];
        V first_hit = zero;
        std::uint32_t first_code = 0;
        bool any = false;
        for (int c = 0; c < 4 && node.child[c] != 0; ++c) {
          V t_near;
          const V hit = child_hit<Slack>(node, c, r, zero, t_max, t_near) & live;
          if (movemask(hit) == 0) continue;
          if (any) {  // the previous one waits (the last child hit goes on first, as when all were pushed)
            assert(sp < kTraversalStack);
            stack[sp].active = first_hit;
            stack[sp].code = first_code;
            ++sp;
          }
          first_hit = hit;
          first_code = node.child[c];
          any = true;
          prefetch_node(nodes, first_code);
        }
        if (any) {
          cur_active = first_hit;
          code = first_code;
          continue;
        }
      }
    }
    if (sp == 0) return;
    --sp;
    cur_active = stack[sp].active;
    code = stack[sp].code;
  }
}

}  // namespace rt::traverse
