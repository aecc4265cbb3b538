#pragma once
// The integrator interface (issue 16): radiance for a batch of camera rays.
// One virtual call per batch of up to kBatch rays, never per ray; each
// implementation runs its batch through World::intersect_n / occluded_n.
// One instance per render thread (they keep per-thread counters/buffers).

#include <cstdint>
#include <memory>

#include <glm/vec3.hpp>

#include "core/geometry/ray.h"
#include "core/render/render_options.h"

namespace rt {

class World;

// Which pixel and which of its samples a camera ray is: what keys the
// random numbers of that sample (core/sampling/rng.h).
struct PixelSample {
  std::uint32_t x = 0, y = 0;  // pixel, image y going down
  std::uint32_t sample = 0;    // 0 .. samples-1
};

class RadianceIntegrator {
 public:
  static constexpr int kBatch = 64;  // at most this many rays per li_batch call
  virtual ~RadianceIntegrator() = default;
  // Linear, unbounded radiance along rays[i] into out[i], i < n <= kBatch;
  // ids[i] names ray i's pixel sample.
  virtual void li_batch(const Ray* rays, const PixelSample* ids, int n, glm::vec3* out) = 0;
  // Rays traced so far (camera and secondary, shadow rays included).
  [[nodiscard]] virtual std::uint64_t rays() const = 0;
};

// The registry: the integrator the world's scene names (Scene::integrator).
[[nodiscard]] std::unique_ptr<RadianceIntegrator> make_integrator(const World& world, const RenderOptions& options);

}  // namespace rt
