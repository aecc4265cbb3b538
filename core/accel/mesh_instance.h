#pragma once
// One placed triangle mesh as the triangle queries read it (plain data, so
// the AVX2 file reads it without calling into the SSE ones): its BVH's
// arrays, the world -> object transform the rays take, and what a hit on
// it reports. Triangle objects (ShapeType::triangle) are gathered into
// world-space meshes of consecutive objects (`group`): no ray transform,
// and triangle j of the group is object `object + j`, primitive 0.

#include <cstddef>
#include <cstdint>
#include <type_traits>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "core/accel/bvh.h"
#include "core/accel/triangle_bvh.h"

namespace rt {

struct MeshInstance {
  const Bvh4Node* nodes = nullptr;       // the mesh's BVH, object space
  const TriangleRecord* records = nullptr;  // indexed leaves, or
  const TriangleBlock* blocks = nullptr;    // copied leaves (TriangleBvh::Layout)
  const glm::vec3* positions = nullptr;  // object space
  const glm::vec3* normals = nullptr;    // per position, or null: flat shading
  // The mesh's vertex indices (3 a triangle), or null for a group (whose
  // triangle j is positions 3 j, 3 j + 1, 3 j + 2): read once per hit.
  const std::uint32_t* indices = nullptr;
  // world -> object: p_obj = m (p - position), d_obj = m d, with
  // m[c * 3 + r] = inverse(rotation * linear)[c][r] (a ray's t is kept).
  float m[9] = {1, 0, 0, 0, 1, 0, 0, 0, 1};
  float position[3] = {0, 0, 0};
  bool identity = true;   // m = I and position = 0: rays are used as given
  bool group = false;     // triangle objects: object + primitive is the object
  std::uint32_t object = 0;
  glm::mat3 normal_to_world{1.0f};  // inverse transpose of rotation * linear
};

// The triangle part of a World as the packet traversals read it.
struct TriangleView {
  const Bvh4Node* top = nullptr;            // the instances' tree (world boxes); null: no triangles
  const MeshInstance* instances = nullptr;  // in the top tree's leaf order
};

// p_obj = m (p - position) and d_obj = m d, as every path computes them
// (lanes::mat_row's order of operations).
template <class T>
[[gnu::always_inline]] inline T splat_as(float x) {
  if constexpr (std::is_same_v<T, float>) {
    return x;
  } else {
    return T::splat(x);
  }
}

template <class T>
[[gnu::always_inline]] inline void to_object(const MeshInstance& mi, const T* o, const T* d, T* o_out, T* d_out) {
  const T wx = o[0] - splat_as<T>(mi.position[0]), wy = o[1] - splat_as<T>(mi.position[1]), wz = o[2] - splat_as<T>(mi.position[2]);
  for (int r = 0; r < 3; ++r) {
    o_out[r] = (splat_as<T>(mi.m[r]) * wx + splat_as<T>(mi.m[3 + r]) * wy) + splat_as<T>(mi.m[6 + r]) * wz;
    d_out[r] = (splat_as<T>(mi.m[r]) * d[0] + splat_as<T>(mi.m[3 + r]) * d[1]) + splat_as<T>(mi.m[6 + r]) * d[2];
  }
}

}  // namespace rt
