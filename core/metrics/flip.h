#pragma once
// LDR-FLIP (Andersson et al., "FLIP: A Difference Evaluator for Alternating
// Images", HPG 2020): a per-pixel perceptual error in [0, 1] between a
// reference and a test 8-bit sRGB image, as seen at a given number of pixels
// per degree of visual angle. Implemented from the paper's pipeline:
//   colour: sRGB -> linear -> YCxCz, each channel filtered by its contrast
//     sensitivity function (a sum of Gaussians in degrees), back to linear RGB
//     clamped to [0, 1], CIELab with the Hunt adjustment, HyAB distance raised
//     to q_c = 0.7 and remapped to [0, 1] by p_c = 0.4, p_t = 0.95 against the
//     green-blue distance;
//   features: edges (first Gaussian derivative) and points (second) of the
//     normalised achromatic channel, sigma = 0.5 * 0.082 degrees; their
//     largest magnitude difference / sqrt(2), raised to q_f = 0.5;
//   error = colour ^ (1 - feature).
// Image borders are clamped (the edge pixel repeats), as in NVIDIA's tool.
// tests/core/metrics/flip_nvidia_test.cpp holds NVIDIA's own means for a set of
// ordinary pairs (noise, blur, shift, brightness, unrelated) and checks ours
// against them (issue 14).

#include <cstdint>
#include <vector>

#include "core/image/image.h"

namespace rt {

// Pixels per degree for a viewer distance_m from a monitor monitor_width_m
// wide showing resolution_x pixels across.
[[nodiscard]] double flip_ppd(double distance_m, double resolution_x, double monitor_width_m);

// The paper's default viewing conditions: 0.7 m from a 0.7 m wide 3840-pixel
// monitor, ~67.02 pixels per degree.
[[nodiscard]] double flip_default_ppd();

struct FlipResult {
  int width = 0;
  int height = 0;
  std::vector<float> error;  // per pixel, rows top to bottom, each in [0, 1]
  double mean = 0.0;
  double max = 0.0;
  // Weighted percentiles: each pixel weighs as much as its error, so these
  // are the errors below which that share of the total error lies.
  double weighted_median = 0.0;
  double weighted_q1 = 0.0;
  double weighted_q3 = 0.0;
};

// The images must have the same size (the caller reports a mismatch); a
// 0-pixel pair gives an empty map with mean 0. ppd must be positive.
[[nodiscard]] FlipResult flip(const Image8& reference, const Image8& test, double ppd = flip_default_ppd());

// The value below which `share` (0..1) of the summed error lies (errors
// weighted by themselves); 0 for an empty or all-zero map.
[[nodiscard]] double flip_weighted_percentile(const std::vector<float>& error, double share);

// The error map in the magma colour map (0 black-purple, 1 pale yellow).
[[nodiscard]] Image8 flip_magma(const FlipResult& result);

}  // namespace rt
