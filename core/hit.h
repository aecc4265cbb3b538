#pragma once

#include <cstdint>

#include <glm/vec3.hpp>

namespace rt {

struct Hit {
  float t = 0.0f;                 // ray parameter; world distance since directions are unit
  glm::vec3 point{0.0f};          // world position
  glm::vec3 normal{0.0f};         // unit, facing the incoming ray (dot(D, N) <= 0)
  bool inside = false;            // the ray came from inside the shape (normal was flipped)
  std::uint32_t object = 0;       // index into Scene::objects
};

}  // namespace rt
