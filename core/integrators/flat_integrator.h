#pragma once
// Lecture 1's flat integrator: the colour of the nearest object, or the
// background; one camera ray a sample, no shading, no secondary rays.

#include <cstdint>

#include "core/integrators/radiance_integrator.h"

namespace rt {

class FlatIntegrator final : public RadianceIntegrator {
 public:
  explicit FlatIntegrator(const World& world) : world_(world) {}

  // The n <= kBatch rays in one World::intersect_n.
  void li_batch(const Ray* rays, const PixelSample* ids, int n, glm::vec3* out) override;
  [[nodiscard]] std::uint64_t rays() const override { return rays_; }

 private:
  const World& world_;
  std::uint64_t rays_ = 0;
};

}  // namespace rt
