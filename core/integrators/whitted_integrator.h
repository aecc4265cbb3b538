#pragma once
// Lecture 2's Whitted integrator (SCENE.md §2): the batched li_batch is the
// renderer's; the recursive li() is kept as the test oracle li_batch must
// match bit for bit. Per-ray code: no allocation, no locks, no virtual calls.

#include <cstddef>
#include <cstdint>

#include <glm/vec3.hpp>

#include "core/integrators/query_log.h"
#include "core/lights/light_set.h"
#include "core/materials/bsdf.h"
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
  // The radiance of a hit of `ray` (at `depth`) whose BSDF is a delta one.
  glm::vec3 specular(const Ray& ray, const Hit& hit, const Bsdf& bsdf, int depth);
  glm::vec3 direct(const Hit& hit);
  // One light's term of direct(): adds it to `sum` when the light is visible.
  void add_light(int light_index, const Hit& hit, glm::vec3& sum);

  // li_batch's steps over one batch's rays, level by level (whitted_integrator.cpp).
  struct Wavefront;
  void sort_level(Wavefront& wf, std::size_t begin, std::size_t count) const;
  void spawn_specular(Wavefront& wf, std::size_t begin, int depth);
  void light_diffuse(Wavefront& wf, std::size_t begin, std::size_t count);
  std::size_t gather_shadow_rays(Wavefront& wf, const Light& light);
  void add_unblocked(Wavefront& wf, std::size_t shadows, int light_index);
  void fold(Wavefront& wf) const;

  const World& world_;
  const Scene& scene_;
  const LightSet& lights_;  // the World's: its punctual lights are Whitted's
  glm::vec3 limit_color_;
  std::uint64_t rays_ = 0;
  QueryLog* log_ = nullptr;
};

}  // namespace rt
