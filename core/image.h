#pragma once
// Framebuffers: linear HDR radiance and the 8-bit image made from it.

#include <cstdint>
#include <vector>

#include "core/scene.h"

namespace rt {

// Linear RGB radiance, rows top to bottom, 3 floats a pixel.
struct HdrImage {
  int width = 0;
  int height = 0;
  std::vector<float> rgb;
};

// 8-bit RGB, rows top to bottom, 3 bytes a pixel.
struct Image8 {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;
};

// Whitted: ACES (lecture 2's rational fit, clamped) -> gamma 1/2.2 -> round(255 v).
// Flat: round(255 clamp(v)), no tone mapping, no gamma.
[[nodiscard]] Image8 to_8bit(const HdrImage& hdr, Integrator integrator);

[[nodiscard]] float aces(float x);
[[nodiscard]] std::uint8_t encode_channel(float linear, Integrator integrator);

}  // namespace rt
