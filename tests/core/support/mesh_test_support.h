#pragma once
// Meshes for the image tests of triangles: a tessellated unit sphere (a
// cube-sphere: each cube face an n x n grid, 12 n^2 triangles, none of zero
// area, wound outwards), and a scene's ellipsoids replaced by it.

#include <array>
#include <cmath>
#include <cstdint>
#include <memory>
#include <numbers>

#include <glm/mat3x3.hpp>

#include "core/geometry/mesh.h"
#include "core/scene/scene.h"

namespace rt::test {

// The unit sphere as 12 n^2 triangles. Each face has its own vertices, but a
// vertex's position is a function of its integer cube-lattice point only, so
// the copies along the seams are bit-identical and the mesh is closed.
// normals: the exact sphere normal at each vertex (smooth shading).
inline std::shared_ptr<Mesh> unit_sphere_mesh(int n, bool normals) {
  auto mesh = std::make_shared<Mesh>();
  for (int axis = 0; axis < 3; ++axis) {
    const int b = (axis + 1) % 3, c = (axis + 2) % 3;  // e_b x e_c = e_axis
    for (const int outer : {n, 0}) {
      const auto first = static_cast<std::uint32_t>(mesh->positions.size());
      for (int i = 0; i <= n; ++i) {
        for (int j = 0; j <= n; ++j) {
          std::array<int, 3> p{};
          p[axis] = outer;
          p[b] = i;
          p[c] = j;
          double d[3];
          for (int k = 0; k < 3; ++k) d[k] = std::tan(std::numbers::pi / 4.0 * (2.0 * p[k] / n - 1.0));
          const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
          const glm::vec3 v(static_cast<float>(d[0] / len), static_cast<float>(d[1] / len),
                            static_cast<float>(d[2] / len));
          mesh->positions.push_back(v);
          if (normals) mesh->normals.push_back(v);
        }
      }
      const auto at = [&](int i, int j) { return first + static_cast<std::uint32_t>(i * (n + 1) + j); };
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          const std::uint32_t q0 = at(i, j), q1 = at(i + 1, j), q2 = at(i + 1, j + 1), q3 = at(i, j + 1);
          if (outer == n) {
            mesh->indices.insert(mesh->indices.end(), {q0, q1, q2, q0, q2, q3});
          } else {
            mesh->indices.insert(mesh->indices.end(), {q0, q2, q1, q0, q3, q2});
          }
        }
      }
    }
  }
  return mesh;
}

// The scene with every ellipsoid replaced by a mesh object placing one shared
// unit_sphere_mesh(n, normals) scaled by the radii (Object::linear), with the
// same position, rotation, colour, material, ior and emission.
inline Scene tessellate_ellipsoids(Scene s, int n, bool normals) {
  const auto index = static_cast<std::uint32_t>(s.meshes.size());
  s.meshes.push_back(unit_sphere_mesh(n, normals));
  for (Object& o : s.objects) {
    if (o.shape != ShapeType::ellipsoid) continue;
    o.shape = ShapeType::mesh;
    o.mesh = index;
    o.linear = glm::mat3(1.0f);
    for (int k = 0; k < 3; ++k) o.linear[k][k] = o.size[k];
    o.size = glm::vec3(1.0f);
  }
  return s;
}

}  // namespace rt::test
