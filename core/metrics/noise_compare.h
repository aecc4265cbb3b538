#pragma once
// A candidate 8-bit image against a Monte Carlo reference that knows its own
// noise (issue 14 item 6; issue 13's block measure): the reference's mean
// image, the per-pixel variance of that mean (core/render/pixel_variance.h) and its
// 8-bit encoding.
//
// The images are cut in square blocks (8x8; partial ones at the right and
// bottom edges count with the pixels they have) and each block's mean per
// channel compared, in 0..255 units: noise averages out within a block, a
// bias does not. The noise of one pixel's 8-bit value is the reference's
// standard deviation carried through the tone map, by the secant
// sigma8 = (T(m + sigma) - T(m - sigma)) / 2 (T the 8-bit encode without
// rounding, m - sigma clamped at 0): unlike a derivative it stays right
// where the tone curve bends or saturates. The candidate is taken to be as
// noisy as the reference (a render at the same samples a pixel), so the
// difference of two block means has variance
//   (2 sum sigma8^2 + 2 n / 12) / n^2
// over the block's n pixels, the n / 12 being each image's rounding to
// integers. A block channel is "over" when it differs by more than k of
// these standard deviations.

#include <array>
#include <cstdint>

#include "core/image/image.h"
#include "core/scene/scene.h"

namespace rt {

struct NoiseCompareResult {
  double block_mad = 0.0;        // mean |candidate - reference| of the block means, 0..255
  double noise_block_mad = 0.0;  // what the noise alone gives: mean of sqrt(2/pi) sd over the block channels
  std::array<double, 3> bias{};  // mean signed difference per channel (candidate - reference), 0..255
  double k = 4.0;
  std::int64_t blocks_over = 0;  // block channels differing by more than k sd
  std::int64_t blocks = 0;       // block channels
  [[nodiscard]] double share_over() const { return blocks ? double(blocks_over) / double(blocks) : 0.0; }
};

// All four images the same size (the caller checks). `mean` and `variance`
// are linear radiance and its square; `integrator` names the tone map.
[[nodiscard]] NoiseCompareResult compare_with_noise(const Image8& candidate, const Image8& reference,
                                                    const HdrImage& mean, const HdrImage& variance,
                                                    Integrator integrator, double k, int block = 8);

}  // namespace rt
