#pragma once
// Monte Carlo path tracing (SCENE.md §8, lectures 3 and 4): emission, the
// background as the light of escaping rays, diffuse bounces sampled from
// the mixture of cosine-weighted and light sampling (MIS with the mixture's
// pdf, practice 4), mirrors, and dielectrics that follow one of their two
// rays. RAY_DEPTH counts the rays of a path; a ray past it returns black.
//
// Batched like Whitted: every bounce of a batch's live paths goes through one
// World::intersect_n. A path is one ray wide, so a batch needs only kBatch
// slots, kept in the instance (one per render thread): nothing allocates
// after construction.

#include <array>
#include <cstdint>
#include <optional>

#include <glm/vec3.hpp>

#include "core/geometry/hit.h"
#include "core/lights/light_set.h"
#include "core/integrators/radiance_integrator.h"

namespace rt {

class PathIntegrator final : public RadianceIntegrator {
 public:
  PathIntegrator(const World& world, const RenderOptions& options);

  void li_batch(const Ray* rays, const PixelSample* ids, int n, glm::vec3* out) override;
  [[nodiscard]] std::uint64_t rays() const override { return rays_; }

  // The first random dimension of a path and how many each bounce takes
  // (core/sampling/rng.h): below kFirstDimension is left to the pixel sampler.
  static constexpr std::uint32_t kFirstDimension = 16;
  static constexpr std::uint32_t kDimensionsPerBounce = 8;

  // Light sampling off: every diffuse bounce cosine-weighted only (tests
  // compare both estimators; homework 3's).
  void set_light_sampling(bool on) { light_sampling_ = on; }

 private:
  const World& world_;
  const Scene& scene_;
  const LightSampler& lights_;  // the area lights of the World's LightSet (the light seam)
  std::uint64_t seed_;
  bool light_sampling_ = true;
  std::uint64_t rays_ = 0;

  // One slot per path of the batch; live paths are listed in live_ (their
  // current rays in rays_buf_, in the same order).
  std::array<glm::vec3, kBatch> sum_{};         // radiance gathered so far
  std::array<glm::vec3, kBatch> throughput_{};  // product of (brdf cos / pdf) so far
  std::array<PixelSample, kBatch> ids_{};       // what keys each path's random numbers
  std::array<std::uint8_t, kBatch> live_{};
  std::array<Ray, kBatch> rays_buf_{};
  std::array<std::optional<Hit>, kBatch> hits_{};
};

}  // namespace rt
