#pragma once
// Where in its pixel each sample's camera ray goes (SCENE.md §7), and the
// further numbers of a sample: (pixel, sample index, dimension) -> [0, 1).
//
// n = 1: the pixel centre (0.5, 0.5), exactly as SCENE.md §2, so one-sample
// renders are byte-identical to the renders before samples existed.
// n > 1: dimensions 0 and 1 (the point in the pixel) are the R2 sequence
// (Roberts 2018: the golden-ratio generalisation with the plastic number
// phi2, x_i = frac(i / phi2), y_i = frac(i / phi2^2)) with a per-pixel
// Cranley-Patterson rotation drawn from core/sampling/rng.h. Why R2 and not Sobol:
//  - every prefix is well spread in 2-D for any n, not only powers of two,
//    and progressive passes (1, 4, 16, ..., n) are prefixes;
//  - it is two integer multiply-adds per sample: in 32-bit fixed point
//    (i * round(2^32 / phi2) mod 2^32) it is exact for any index, so no
//    float drift over large sample counts and the same bits everywhere;
//  - the per-pixel rotation, keyed by (seed, pixel), decorrelates
//    neighbouring pixels (no visible lattice pattern) and makes the seed
//    change every sample position, while staying deterministic.
// Owen-scrambled Sobol converges a little faster at powers of two but needs
// direction tables and a scrambling hash per dimension; an integrator that
// wants more dimensions than the pixel point gets them from CounterRng.
// Dimensions >= 2 are CounterRng(seed, x, y, sample) at that dimension.
// Concrete and inline: called per camera ray, so no virtual call.

#include <cstdint>

#include <glm/vec2.hpp>

#include "core/integrators/radiance_integrator.h"
#include "core/sampling/rng.h"

namespace rt {

class Sampler {
 public:
  // round(2^32 / phi2) and round(2^32 / phi2^2), phi2 = 1.3247179572447460...
  static constexpr std::uint32_t kR2X = 3242174889u;
  static constexpr std::uint32_t kR2Y = 2447445414u;
  // The rotation's stream: a sample index no render reaches (samples < 2^31).
  static constexpr std::uint32_t kRotationStream = 0xffffffffu;

  Sampler(int samples, std::uint64_t seed) : centre_(samples <= 1), seed_(seed) {}

  // Whether every sample is the pixel centre (n = 1).
  [[nodiscard]] bool centred() const { return centre_; }

  // The point in pixel s.x, s.y of sample s.sample: both in [0, 1).
  [[nodiscard]] glm::vec2 pixel_point(const PixelSample& s) const {
    if (centre_) return {0.5f, 0.5f};
    CounterRng rotation(seed_, s.x, s.y, kRotationStream);
    const std::uint32_t rx = rotation.next_u32();
    const std::uint32_t ry = rotation.next_u32();
    return {to_unit(rx + s.sample * kR2X), to_unit(ry + s.sample * kR2Y)};
  }

  // Number `dimension` of sample s, in [0, 1); 0 and 1 are pixel_point().
  [[nodiscard]] float get(const PixelSample& s, std::uint32_t dimension) const {
    if (dimension < 2) {
      const glm::vec2 p = pixel_point(s);
      return dimension == 0 ? p.x : p.y;
    }
    CounterRng rng(seed_, s.x, s.y, s.sample);
    rng.seek(dimension);
    return rng.uniform();
  }

 private:
  // The top 24 bits, so the float is exact and below 1.
  static float to_unit(std::uint32_t u) { return static_cast<float>(u >> 8) * 0x1p-24f; }

  bool centre_;
  std::uint64_t seed_;
};

}  // namespace rt
