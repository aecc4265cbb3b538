#pragma once
// Sampling directions towards the emitting objects of a path-traced scene
// (lecture 4, practice 4): a light chosen uniformly, then a point on its
// surface (a box: uniform by area; an ellipsoid: a uniform point of the unit
// sphere scaled by the radii), and the density of that procedure for any
// direction, in solid angle: the sum over every light of every point where
// the ray crosses that light, p_area(y) |x - y|^2 / |cos theta_y|, divided by
// the number of lights. Planes are never sampled (they have no finite area).
// Occlusion plays no part: the path's own ray finds what it really hits.

#include <cstdint>
#include <vector>

#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "core/scene/scene.h"

namespace rt {

class LightSampler {
 public:
  // The objects with non-zero emission that are boxes, ellipsoids or
  // triangles, and the triangles of emitting meshes while they number at
  // most kMaxMeshLights (each triangle is one light; a triangle: a uniform
  // point by area, density t^2 / (|cos| area)).
  explicit LightSampler(const Scene& scene);
  static constexpr std::size_t kMaxMeshLights = 256;

  [[nodiscard]] bool empty() const { return lights_.empty(); }
  [[nodiscard]] std::size_t size() const { return lights_.size(); }

  // A unit direction from x towards a point on a light; u[0] picks the
  // light, u[1] the box face, u[2], u[3] the point (each uniform in [0, 1)).
  [[nodiscard]] glm::vec3 sample(const glm::vec3& x, const float u[4]) const;
  // The density (per steradian) that sample() returns the unit direction d
  // from x: 0 when the ray (x, d) misses every light.
  [[nodiscard]] float pdf(const glm::vec3& x, const glm::vec3& d) const;

  // One light's parts of the above (the light seam's per-light queries,
  // core/lights/light_set.h): light e's point for u[0] (the box face),
  // u[1], u[2] (the point), as sample() draws it; the density of sampling
  // light e alone (per steradian, from x along unit d); its emitted
  // radiance, its area, and whether it emits from both sides (a triangle).
  [[nodiscard]] glm::vec3 point_on(std::size_t e, const float u[3]) const;
  [[nodiscard]] float pdf_of(std::size_t e, const glm::vec3& x, const glm::vec3& d) const;
  [[nodiscard]] const glm::vec3& emission(std::size_t e) const { return lights_[e].emission; }
  [[nodiscard]] float area(std::size_t e) const { return lights_[e].area; }
  [[nodiscard]] bool two_sided(std::size_t e) const { return lights_[e].shape == ShapeType::triangle; }

 private:
  // Triangles: position = A, size = B - A, inv_size = C - A, inv_size2 =
  // the unit normal, inv_measure = 1 / area (world space, to_local = I).
  struct Emitter {
    glm::mat3 to_local{1.0f};  // world -> object rotation
    glm::mat3 to_world{1.0f};
    glm::vec3 position{0.0f};
    glm::vec3 size{1.0f};      // radii or half sizes
    glm::vec3 inv_size{1.0f};  // 1 / size
    glm::vec3 inv_size2{1.0f}; // 1 / size^2
    ShapeType shape = ShapeType::ellipsoid;
    // Box: the cumulative shares of the face pairs normal to x, y, z (the
    // last is 1); ellipsoid: unused.
    float face_cdf[2] = {0.0f, 0.0f};
    // Box: 1 / surface area; ellipsoid: 1 / (4 pi rx ry rz).
    float inv_measure = 0.0f;
    float area = 0.0f;           // surface area (an ellipsoid's by Thomsen's approximation, within 1.1 %)
    glm::vec3 emission{0.0f};    // Le, the object's
  };
  void add_triangle(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c, const glm::vec3& emission);
  [[nodiscard]] static float pdf_one(const Emitter& e, const glm::vec3& o, const glm::vec3& d);
  [[nodiscard]] static glm::vec3 point_of(const Emitter& e, const float u[3]);

  std::vector<Emitter> lights_;
  float inv_count_ = 0.0f;
};

}  // namespace rt
