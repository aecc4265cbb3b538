#pragma once
// The scene model of SCENE.md §1: what both encodings decode to and what the
// renderer consumes. Plain data, no behaviour; validation lives in the codecs.
// Values are kept as written (so encodings round-trip exactly); the renderer
// normalises directions and quaternions when it prepares a World.

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "core/geometry/mesh.h"

namespace rt {

// How radiance is computed (SCENE.md §1, §8). Name <-> value: core/integrators/integrator_name.h.
enum class Integrator : std::uint8_t { whitted, flat, path };
// triangle and mesh: SCENE.md §5 (homework 5's TRIANGLE, JSON mesh, glTF meshes).
enum class ShapeType : std::uint8_t { plane, ellipsoid, box, triangle, mesh };
enum class Material : std::uint8_t { diffuse, metallic, dielectric };
enum class LightType : std::uint8_t { directional, point };

struct Camera {
  glm::vec3 position{0.0f};            // world units
  glm::vec3 right{1.0f, 0.0f, 0.0f};   // used as given (not normalised), as the course does
  glm::vec3 up{0.0f, 1.0f, 0.0f};
  glm::vec3 forward{0.0f, 0.0f, -1.0f};
  float fov_x = 1.5708f;               // horizontal field of view, radians, 0 < fov_x < pi
};

struct Light {
  LightType type = LightType::directional;
  glm::vec3 intensity{0.0f};               // unbounded RGB amount of light
  glm::vec3 direction{0.0f, 1.0f, 0.0f};   // directional: towards the light (any length > 0)
  glm::vec3 position{0.0f};                // point: world position
  glm::vec3 attenuation{1.0f, 0.0f, 0.0f}; // point: c0 + c1 R + c2 R^2
};

struct Object {
  ShapeType shape = ShapeType::ellipsoid;
  // plane: normal (any length > 0); ellipsoid: radii; box: half sizes (|x| <= sx, ...).
  glm::vec3 size{1.0f};
  glm::vec3 position{0.0f};
  glm::quat rotation{1.0f, 0.0f, 0.0f, 0.0f};  // (w, x, y, z) in glm order; any length > 0
  glm::vec3 color{1.0f};
  Material material = Material::diffuse;
  float ior = 1.5f;  // dielectric only
  glm::vec3 emission{0.0f};  // path integrator: emitted radiance Le (SCENE.md §8); unbounded

  // triangle: the object-space vertices A, B, C (SCENE.md §5); the outer
  // normal is normalize((B - A) x (C - A)). Unused by the other shapes.
  std::array<glm::vec3, 3> vertices{};
  // mesh: index into Scene::meshes (a mesh is stored once however many
  // objects place it), and the linear part applied to its positions before
  // rotation and position: world = position + rotate(rotation, linear * p).
  // Identity for text and JSON unless given; a glTF node's full matrix
  // (non-uniform scale, shear) lands here with rotation = identity and
  // position = its translation. Normals transform by its inverse transpose.
  std::uint32_t mesh = 0;
  glm::mat3 linear{1.0f};
};

struct Scene {
  int width = 0;   // pixels, >= 1
  int height = 0;  // pixels, >= 1
  glm::vec3 background{0.0f};
  Camera camera;
  int ray_depth = 8;  // at most this many rays on a path (camera ray included)
  glm::vec3 ambient{0.0f};
  std::vector<Light> lights;
  std::vector<Object> objects;
  // The meshes that ShapeType::mesh objects place, shared (immutable once
  // decoded) so copying a Scene never copies a million triangles.
  std::vector<std::shared_ptr<const Mesh>> meshes;
  Integrator integrator = Integrator::whitted;
  int samples = 1;  // samples per pixel (SCENE.md §7), >= 1; 1 is the pixel-centre ray
};

}  // namespace rt
