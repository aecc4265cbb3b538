#pragma once

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

namespace rt {

struct Ray {
  glm::vec3 origin{0.0f};
  glm::vec3 direction{0.0f, 0.0f, -1.0f};  // unit length for every ray the renderer makes
};

// The one offset of SCENE.md §2 for every secondary ray (shadow, reflected,
// refracted): large enough to clear float error at scene scales of ~10 units.
inline constexpr float kSpawnEpsilon = 1e-4f;

// A ray leaving `p` in `direction`, nudged by kSpawnEpsilon along `offset_dir`
// (the facing normal for shadow rays, the ray's own direction otherwise).
[[nodiscard]] inline Ray spawn_ray(const glm::vec3& p, const glm::vec3& offset_dir,
                                   const glm::vec3& direction) {
  return Ray{p + kSpawnEpsilon * offset_dir, direction};
}

[[nodiscard]] inline glm::vec3 ray_at(const Ray& r, float t) { return r.origin + t * r.direction; }

}  // namespace rt
