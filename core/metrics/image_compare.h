#pragma once
// Per-channel comparison of two 8-bit images, as the grading service and the
// golden-image tests judge renders.

#include <cstdint>

#include "core/image/image.h"

namespace rt {

struct CompareResult {
  double mean_abs_diff = 0.0;   // over all channels, 0..255 units
  int max_abs_diff = 0;         // largest channel difference
  double rmse = 0.0;            // over all channels
  double psnr_db = 0.0;         // +inf when identical
  int threshold = 8;            // a pixel is "over" when any channel differs by more than this
  std::int64_t pixels_over = 0;
  std::int64_t pixels_exact = 0;  // pixels equal in all three channels
  std::int64_t pixels = 0;
  [[nodiscard]] double share_over() const { return pixels ? double(pixels_over) / double(pixels) : 0.0; }
  [[nodiscard]] double share_exact() const { return pixels ? double(pixels_exact) / double(pixels) : 1.0; }
};

// Images must have the same size (the caller reports a mismatch).
[[nodiscard]] CompareResult compare_images(const Image8& actual, const Image8& expected, int threshold = 8);

// Where the images differ: black where equal, pixels within the threshold in
// dark blue, pixels over it in red scaled by the difference (128 + the largest
// channel difference). So that a few isolated pixels stay visible in a large
// image, each differing pixel is also marked by the square of radius
// diff_mark_radius() around it: dark blue (0, 0, 96) around pixels within the
// threshold, red (200, 0, 0) around pixels over it (red wins); the differing
// pixels themselves keep their own colour.
[[nodiscard]] Image8 diff_image(const Image8& actual, const Image8& expected, int threshold = 8);

// The mark radius in pixels: max(width, height) / 480, so 0 (no squares) up to
// 479 pixels, 4 at 1920x1080 (9x9 squares, ~3 screen pixels when shown 600 wide).
[[nodiscard]] int diff_mark_radius(int width, int height);

}  // namespace rt
