#pragma once

#include <cstdint>

#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

namespace rt {

struct Hit {
  float t = 0.0f;                 // ray parameter; world distance since directions are unit
  glm::vec3 point{0.0f};          // world position
  glm::vec3 normal{0.0f};         // unit, facing the incoming ray (dot(D, N) <= 0)
  // The shading normal (SCENE.md §5): what lighting, reflection and
  // refraction use, facing the same side as `normal`. A mesh with per-vertex
  // normals interpolates them; everywhere else it equals `normal`, whose job
  // is then only inside/outside and the direction of epsilon offsets.
  glm::vec3 shading{0.0f};
  bool inside = false;            // the ray came from inside the shape (normal was flipped)
  std::uint32_t object = 0;       // index into Scene::objects
  // Which primitive of the object (a mesh's triangle; 0 for the analytic
  // shapes, which are one primitive each) and where on it: a triangle's
  // barycentrics (b1, b2) of its second and third vertex; (0, 0) for the
  // analytic shapes. Equal t resolves to the lower (object, primitive).
  std::uint32_t primitive = 0;
  glm::vec2 barycentric{0.0f};
};

}  // namespace rt
