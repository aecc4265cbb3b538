#include "bench/mesh_scenes.h"

#include <array>
#include <cmath>
#include <cstdint>
#include <numbers>
#include <unordered_map>

#include <glm/geometric.hpp>

namespace rt::bench {
namespace {

// The asteroid's radius along unit direction d: 2 plus small bumps of three
// scales. The bumps' slopes stay well below 1, so the surface is star-shaped
// around the origin and radial displacement keeps every triangle outward.
double asteroid_radius(double x, double y, double z) {
  const double bumps = 0.06 * std::sin(5.0 * x + 1.0) * std::sin(6.0 * y + 2.0) * std::sin(7.0 * z + 3.0) +
                       0.02 * std::sin(17.0 * x + 13.0 * y) + 0.01 * std::sin(31.0 * z + 29.0 * x);
  return 2.0 * (1.0 + bumps);
}

// Camera at `from` looking at `at`, y up, horizontal field of view fov_x.
Camera look_at(glm::vec3 from, glm::vec3 at, float fov_x) {
  Camera c;
  c.position = from;
  c.forward = glm::normalize(at - from);
  c.right = glm::normalize(glm::cross(c.forward, glm::vec3(0.0f, 1.0f, 0.0f)));
  c.up = glm::cross(c.right, c.forward);
  c.fov_x = fov_x;
  return c;
}

Object make(ShapeType shape, glm::vec3 size, glm::vec3 position, glm::vec3 color, Material material) {
  Object o;
  o.shape = shape;
  o.size = size;
  o.position = position;
  o.color = color;
  o.material = material;
  return o;
}

}  // namespace

std::shared_ptr<const Mesh> asteroid_mesh(int n) {
  auto mesh = std::make_shared<Mesh>();
  const std::int64_t side = n + 1;
  std::unordered_map<std::int64_t, std::uint32_t> index_of;
  index_of.reserve(static_cast<std::size_t>(6 * side * side));
  mesh->positions.reserve(static_cast<std::size_t>(6 * side * side));
  mesh->indices.reserve(static_cast<std::size_t>(36) * n * n);
  // The vertex at cube lattice point p (each coordinate in [0, n], one of
  // them 0 or n): equal-angle cube-sphere direction, then displaced.
  const auto vertex = [&](const std::array<int, 3>& p) {
    const std::int64_t key = (p[0] * side + p[1]) * side + p[2];
    const auto [it, fresh] = index_of.try_emplace(key, static_cast<std::uint32_t>(mesh->positions.size()));
    if (fresh) {
      double d[3];
      for (int k = 0; k < 3; ++k) d[k] = std::tan(std::numbers::pi / 4.0 * (2.0 * p[k] / n - 1.0));
      const double len = std::sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2]);
      const double r = asteroid_radius(d[0] / len, d[1] / len, d[2] / len) / len;
      mesh->positions.emplace_back(static_cast<float>(d[0] * r), static_cast<float>(d[1] * r),
                                   static_cast<float>(d[2] * r));
    }
    return it->second;
  };
  for (int axis = 0; axis < 3; ++axis) {
    const int b = (axis + 1) % 3, c = (axis + 2) % 3;  // e_b x e_c = e_axis
    for (const int outer : {n, 0}) {
      for (int i = 0; i < n; ++i) {
        for (int j = 0; j < n; ++j) {
          std::array<std::uint32_t, 4> q{};  // (i, j), (i+1, j), (i+1, j+1), (i, j+1)
          const int di[4] = {0, 1, 1, 0}, dj[4] = {0, 0, 1, 1};
          for (int k = 0; k < 4; ++k) {
            std::array<int, 3> p{};
            p[axis] = outer;
            p[b] = i + di[k];
            p[c] = j + dj[k];
            q[k] = vertex(p);
          }
          // Counter-clockwise seen from outside: on the +axis face the (b, c)
          // order is, on the -axis face it is reversed.
          if (outer == n) {
            mesh->indices.insert(mesh->indices.end(), {q[0], q[1], q[2], q[0], q[2], q[3]});
          } else {
            mesh->indices.insert(mesh->indices.end(), {q[0], q[2], q[1], q[0], q[3], q[2]});
          }
        }
      }
    }
  }
  return mesh;
}

int asteroid_grid_for(long triangles) {
  int n = 1;
  while (12L * n * n < triangles) ++n;
  return n;
}

Scene asteroid_scene(int n) {
  Scene s;
  s.width = 800;
  s.height = 600;
  s.ray_depth = 5;
  s.background = {0.4f, 0.55f, 0.85f};
  s.ambient = {0.05f, 0.05f, 0.05f};
  s.camera = look_at({0.0f, 2.6f, 7.5f}, {0.6f, 1.6f, 0.0f}, 1.0f);
  Light sun;
  sun.type = LightType::directional;
  sun.direction = {0.4f, 0.8f, 0.45f};
  sun.intensity = {0.9f, 0.85f, 0.8f};
  Light lamp;
  lamp.type = LightType::point;
  lamp.position = {-3.0f, 5.0f, 3.0f};
  lamp.intensity = {2.0f, 1.8f, 1.5f};
  lamp.attenuation = {1.0f, 0.0f, 0.02f};
  s.lights = {sun, lamp};
  s.meshes.push_back(asteroid_mesh(n));
  Object rock = make(ShapeType::mesh, glm::vec3(1.0f), {0.0f, 2.1f, 0.0f}, {0.8f, 0.7f, 0.55f}, Material::diffuse);
  rock.mesh = 0;
  s.objects.push_back(make(ShapeType::plane, {0.0f, 1.0f, 0.0f}, glm::vec3(0.0f), glm::vec3(0.6f), Material::diffuse));
  s.objects.push_back(rock);
  s.objects.push_back(make(ShapeType::ellipsoid, glm::vec3(1.0f), {3.3f, 1.0f, 0.8f}, glm::vec3(0.9f),
                           Material::metallic));
  return s;
}

Scene whitted_dragon(Scene course) {
  course.integrator = Integrator::whitted;
  course.samples = 1;
  course.ambient = {0.05f, 0.05f, 0.05f};
  Light lamp;
  lamp.type = LightType::point;
  lamp.position = {0.0f, 4.7f, 0.0f};  // the panel is the box |x|, |z| <= 2 around y = 5 +- 0.1
  lamp.intensity = {3.0f, 3.0f, 3.0f};
  lamp.attenuation = {1.0f, 0.0f, 0.05f};
  course.lights.push_back(lamp);
  return course;
}

}  // namespace rt::bench
