#pragma once
// The render-ready form of a Scene: object-space transforms precomputed, the
// nearest-hit query and the shadow query. Built once per render, read-only and
// shared by all render threads afterwards.

#include <cstdint>
#include <optional>
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "core/hit.h"
#include "core/interval.h"
#include "core/ray.h"
#include "core/scene.h"

namespace rt {

class World {
 public:
  explicit World(const Scene& scene);

  // The nearest hit with t in `range`, its normal facing the ray.
  [[nodiscard]] std::optional<Hit> intersect(const Ray& ray, Interval range = {}) const;
  // Whether anything lies on the ray with 0 < t < t_max (a shadow query: no normal, any hit).
  [[nodiscard]] bool occluded(const Ray& ray, float t_max) const;

  [[nodiscard]] const Scene& scene() const { return scene_; }
  // The scene's lights with unit directions.
  [[nodiscard]] const std::vector<Light>& lights() const { return lights_; }

 private:
  struct Prepared {
    glm::mat3 to_local{1.0f};  // world -> object rotation (Q conjugate)
    glm::mat3 to_world{1.0f};  // object -> world rotation (Q)
    glm::vec3 position{0.0f};
    glm::vec3 size{1.0f};      // plane: world unit normal; ellipsoid: 1 / radii; box: half sizes
    ShapeType shape = ShapeType::ellipsoid;
    std::uint32_t index = 0;   // into scene_.objects
  };

  // Nearest t of one prepared object, or +inf.
  [[nodiscard]] static float hit_t(const Prepared& p, const Ray& ray, Interval range);
  [[nodiscard]] Hit make_hit(const Prepared& p, const Ray& ray, float t) const;

  const Scene& scene_;
  std::vector<Prepared> prepared_;
  std::vector<Light> lights_;
};

}  // namespace rt
