#pragma once
// A triangle mesh as the scene model holds it (SCENE.md §5, §6): object-space
// positions, three indices a triangle, optional per-vertex normals. Plain
// data; the codecs check it (every index < positions.size(), finite
// positions, normals empty or one per position) before a World reads it.

#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

namespace rt {

struct Mesh {
  std::vector<glm::vec3> positions;     // object space
  std::vector<std::uint32_t> indices;   // 3 per triangle, each < positions.size()
  std::vector<glm::vec3> normals;       // empty, or one per position (any length > 0): smooth shading

  [[nodiscard]] std::size_t triangle_count() const { return indices.size() / 3; }
};

}  // namespace rt
