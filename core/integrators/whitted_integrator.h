#pragma once
// Lecture 2's Whitted integrator (SCENE.md §2): the batched li_batch is the
// renderer's; the recursive li() is kept as the test oracle li_batch must
// match bit for bit. Per-ray code: no allocation, no locks, no virtual calls.

#include <cstdint>

#include <glm/vec3.hpp>

#include "core/integrators/query_log.h"
#include "core/integrators/radiance_integrator.h"
#include "core/geometry/ray.h"
#include "core/render/render_options.h"
#include "core/accel/world.h"

namespace rt {

class WhittedIntegrator final : public RadianceIntegrator {
 public:
  WhittedIntegrator(const World& world, const RenderOptions& options);

  // Radiance arriving along a camera ray (linear, unbounded): the recursive
  // oracle, one query at a time.
  [[nodiscard]] glm::vec3 li(const Ray& ray) { return trace(ray, 1); }

  // li() of n <= kBatch camera rays into out[], bit-identical per ray (the
  // sample ids are not needed: Whitted is deterministic per ray), with
  // the queries grouped by kind: each level of the rays' trees (camera rays,
  // then their reflected and refracted rays, ...) in one World::intersect_n,
  // then each light's shadow rays of that level's diffuse hits in one
  // World::occluded_n, so a small scene is traced four rays at a time.
  void li_batch(const Ray* rays, const PixelSample* ids, int n, glm::vec3* out) override;
  // Rays traced so far (camera, reflected, refracted and shadow rays).
  [[nodiscard]] std::uint64_t rays() const override { return rays_; }
  // Every World query from now on is also reported to `log` (null: none).
  void set_log(QueryLog* log) { log_ = log; }

 private:
  // `depth` counts the rays on the path so far, this one included.
  glm::vec3 trace(const Ray& ray, int depth);
  // The radiance of a metallic or dielectric hit of `ray` (at `depth`).
  glm::vec3 specular(const Ray& ray, const Hit& hit, const Object& obj, int depth);
  glm::vec3 direct(const Hit& hit);
  // One light's term of direct(): adds it to `sum` when the light is visible.
  void add_light(const Light& light, int light_index, const Hit& hit, glm::vec3& sum);

  const World& world_;
  const Scene& scene_;
  glm::vec3 limit_color_;
  std::uint64_t rays_ = 0;
  QueryLog* log_ = nullptr;
};

}  // namespace rt
