#pragma once
// What one light gives a diffuse hit before its shadow test (lecture 2): the
// direction to the light, how far the shadow ray must stay clear, and the
// term it adds when nothing blocks it.

#include <limits>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "core/geometry/hit.h"
#include "core/scene/scene.h"

namespace rt {

struct LightSample {
  glm::vec3 l{0.0f};       // unit direction from the hit towards the light
  float t_max = 0.0f;      // shadow ray length: the distance to a point light, +inf for a directional one
  float cos_theta = 0.0f;  // dot(l, normal); <= 0: the light is behind the surface (no term, no shadow ray)
  glm::vec3 term{0.0f};    // intensity (attenuated for a point light) * cos_theta
};

// `light.direction` must be unit (World::lights() has it so).
[[nodiscard]] inline LightSample sample_light(const Light& light, const Hit& hit) {
  LightSample s;
  glm::vec3 intensity = light.intensity;
  if (light.type == LightType::directional) {
    s.l = light.direction;
    s.t_max = std::numeric_limits<float>::infinity();
  } else {
    const glm::vec3 to_light = light.position - hit.point;
    const float r = glm::length(to_light);
    s.l = to_light / r;
    s.t_max = r;
    const glm::vec3& c = light.attenuation;
    intensity /= c.x + c.y * r + c.z * r * r;
  }
  s.cos_theta = glm::dot(s.l, hit.shading);  // lighting by the shading normal (SCENE.md §5)
  s.term = intensity * s.cos_theta;
  return s;
}

}  // namespace rt
