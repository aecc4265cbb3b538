#include "core/metrics/noise_compare.h"

#include <algorithm>
#include <cmath>
#include <numbers>

namespace rt {
namespace {

// The 8-bit encode of image.cpp before its rounding, 0..255.
double encode_continuous(double v, Integrator integrator) {
  if (traits(integrator).tone_map == ToneMap::aces_gamma) v = std::pow(static_cast<double>(aces(static_cast<float>(v))), 1.0 / 2.2);
  if (!(v > 0.0)) v = 0.0;
  if (v > 1.0) v = 1.0;
  return 255.0 * v;
}

}  // namespace

NoiseCompareResult compare_with_noise(const Image8& candidate, const Image8& reference, const HdrImage& mean,
                                      const HdrImage& variance, Integrator integrator, double k, int block) {
  NoiseCompareResult r;
  r.k = k;
  const int w = reference.width, h = reference.height;
  block = std::max(1, block);
  double mad_sum = 0.0, noise_mad_sum = 0.0;
  std::array<double, 3> bias_sum{};
  for (int by = 0; by < h; by += block) {
    for (int bx = 0; bx < w; bx += block) {
      std::array<double, 3> diff{}, noise{};
      int count = 0;
      for (int y = by; y < std::min(h, by + block); ++y) {
        for (int x = bx; x < std::min(w, bx + block); ++x) {
          const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + x) * 3;
          for (std::size_t c = 0; c < 3; ++c) {
            diff[c] += static_cast<double>(candidate.rgb[i + c]) - static_cast<double>(reference.rgb[i + c]);
            const double m = mean.rgb[i + c];
            const double sd = std::sqrt(std::max(0.0, static_cast<double>(variance.rgb[i + c])));
            const double s8 =
                sd > 0.0 ? 0.5 * (encode_continuous(m + sd, integrator) - encode_continuous(std::max(0.0, m - sd), integrator))
                         : 0.0;
            noise[c] += s8 * s8;
          }
          ++count;
        }
      }
      const double n = count;
      for (std::size_t c = 0; c < 3; ++c) {
        const double sd = std::sqrt((2.0 * noise[c] + 2.0 * n / 12.0) / (n * n));
        const double d = diff[c] / n;
        mad_sum += std::fabs(d);
        noise_mad_sum += std::sqrt(2.0 / std::numbers::pi) * sd;
        bias_sum[c] += diff[c];
        if (std::fabs(d) > k * sd) ++r.blocks_over;
        ++r.blocks;
      }
    }
  }
  if (r.blocks > 0) {
    r.block_mad = mad_sum / static_cast<double>(r.blocks);
    r.noise_block_mad = noise_mad_sum / static_cast<double>(r.blocks);
  }
  const double pixels = static_cast<double>(w) * static_cast<double>(h);
  for (std::size_t c = 0; c < 3; ++c) r.bias[c] = pixels > 0 ? bias_sum[c] / pixels : 0.0;
  return r;
}

}  // namespace rt
