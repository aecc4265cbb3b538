#pragma once
// Deterministic meshes for the triangle tests and the triangle benchmark:
// an icosphere (closed, outward winding), a cube of 12 triangles, a grid.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <map>
#include <memory>
#include <utility>

#include <glm/geometric.hpp>

#include "core/geometry/mesh.h"
#include "core/scene/scene.h"

namespace rt::test {

// A unit icosphere: the icosahedron with every triangle split in four
// `levels` times, vertices pushed onto the sphere; 20 * 4^levels triangles,
// wound so (B - A) x (C - A) points outwards.
inline Mesh icosphere(int levels) {
  Mesh m;
  const float t = (1.0f + std::sqrt(5.0f)) / 2.0f;
  const glm::vec3 v[12] = {{-1, t, 0}, {1, t, 0}, {-1, -t, 0}, {1, -t, 0}, {0, -1, t}, {0, 1, t},
                           {0, -1, -t}, {0, 1, -t}, {t, 0, -1}, {t, 0, 1}, {-t, 0, -1}, {-t, 0, 1}};
  for (const glm::vec3& p : v) m.positions.push_back(glm::normalize(p));
  m.indices = {0, 11, 5, 0, 5, 1, 0, 1, 7, 0, 7, 10, 0, 10, 11, 1, 5, 9, 5, 11, 4, 11, 10, 2, 10, 7, 6, 7, 1, 8,
               3, 9, 4, 3, 4, 2, 3, 2, 6, 3, 6, 8, 3, 8, 9, 4, 9, 5, 2, 4, 11, 6, 2, 10, 8, 6, 7, 9, 8, 1};
  for (int level = 0; level < levels; ++level) {
    std::map<std::pair<std::uint32_t, std::uint32_t>, std::uint32_t> mid;
    auto midpoint = [&](std::uint32_t a, std::uint32_t b) {
      const auto key = std::minmax(a, b);
      const auto it = mid.find(key);
      if (it != mid.end()) return it->second;
      m.positions.push_back(glm::normalize(m.positions[a] + m.positions[b]));
      const auto index = static_cast<std::uint32_t>(m.positions.size() - 1);
      mid.emplace(key, index);
      return index;
    };
    std::vector<std::uint32_t> next;
    for (std::size_t i = 0; i < m.indices.size(); i += 3) {
      const std::uint32_t a = m.indices[i], b = m.indices[i + 1], c = m.indices[i + 2];
      const std::uint32_t ab = midpoint(a, b), bc = midpoint(b, c), ca = midpoint(c, a);
      next.insert(next.end(), {a, ab, ca, b, bc, ab, c, ca, bc, ab, bc, ca});
    }
    m.indices = std::move(next);
  }
  return m;
}

// The cube [-1, 1]^3 as 12 outward-wound triangles.
inline Mesh cube() {
  Mesh m;
  for (int i = 0; i < 8; ++i) {
    m.positions.emplace_back((i & 1) != 0 ? 1.0f : -1.0f, (i & 2) != 0 ? 1.0f : -1.0f, (i & 4) != 0 ? 1.0f : -1.0f);
  }
  m.indices = {0, 2, 1, 1, 2, 3,   // z = -1
               4, 5, 6, 5, 7, 6,   // z = +1
               0, 1, 4, 1, 5, 4,   // y = -1
               2, 6, 3, 3, 6, 7,   // y = +1
               0, 4, 2, 2, 4, 6,   // x = -1
               1, 3, 5, 3, 7, 5};  // x = +1
  return m;
}

// A Scene object placing mesh `index`.
inline Object mesh_object(std::uint32_t index, glm::vec3 position = glm::vec3(0.0f),
                          glm::quat rotation = glm::quat(1.0f, 0.0f, 0.0f, 0.0f), glm::mat3 linear = glm::mat3(1.0f)) {
  Object o;
  o.shape = ShapeType::mesh;
  o.mesh = index;
  o.position = position;
  o.rotation = rotation;
  o.linear = linear;
  return o;
}

// The mesh's triangles as triangle objects (identity placement).
inline std::vector<Object> triangle_objects(const Mesh& m) {
  std::vector<Object> out;
  for (std::size_t i = 0; i < m.triangle_count(); ++i) {
    Object o;
    o.shape = ShapeType::triangle;
    for (int k = 0; k < 3; ++k) o.vertices[static_cast<std::size_t>(k)] = m.positions[m.indices[3 * i + static_cast<std::size_t>(k)]];
    out.push_back(o);
  }
  return out;
}

}  // namespace rt::test
