#include "core/metrics/image_compare.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <vector>

namespace rt {

CompareResult compare_images(const Image8& a, const Image8& b, int threshold) {
  CompareResult r;
  r.threshold = threshold;
  r.pixels = static_cast<std::int64_t>(a.width) * a.height;
  std::uint64_t sum_abs = 0, sum_sq = 0;
  for (std::int64_t i = 0; i < r.pixels; ++i) {
    int worst = 0;
    for (int c = 0; c < 3; ++c) {
      const int d = std::abs(int(a.rgb[i * 3 + c]) - int(b.rgb[i * 3 + c]));
      sum_abs += static_cast<std::uint64_t>(d);
      sum_sq += static_cast<std::uint64_t>(d * d);
      worst = std::max(worst, d);
    }
    r.max_abs_diff = std::max(r.max_abs_diff, worst);
    if (worst > threshold) ++r.pixels_over;
    if (worst == 0) ++r.pixels_exact;
  }
  const double n = static_cast<double>(std::max<std::int64_t>(1, r.pixels * 3));
  r.mean_abs_diff = static_cast<double>(sum_abs) / n;
  r.rmse = std::sqrt(static_cast<double>(sum_sq) / n);
  r.psnr_db = r.rmse == 0.0 ? std::numeric_limits<double>::infinity() : 20.0 * std::log10(255.0 / r.rmse);
  return r;
}

int diff_mark_radius(int width, int height) { return std::max(width, height) / 480; }

Image8 diff_image(const Image8& a, const Image8& b, int threshold) {
  Image8 out;
  out.width = a.width;
  out.height = a.height;
  out.rgb.assign(a.rgb.size(), 0);
  const std::size_t w = static_cast<std::size_t>(std::max(0, a.width));
  const std::size_t h = static_cast<std::size_t>(std::max(0, a.height));
  // Per pixel: 0 equal, 1 within the threshold, 2 over it.
  std::vector<std::uint8_t> cls(w * h, 0);
  for (std::size_t i = 0; i < w * h; ++i) {
    int worst = 0;
    for (int c = 0; c < 3; ++c) worst = std::max(worst, std::abs(int(a.rgb[i * 3 + c]) - int(b.rgb[i * 3 + c])));
    if (worst == 0) continue;
    if (worst <= threshold) {
      cls[i] = 1;
      out.rgb[i * 3 + 2] = 96;
    } else {
      cls[i] = 2;
      out.rgb[i * 3 + 0] = static_cast<std::uint8_t>(std::min(255, 128 + worst));
    }
  }
  const auto r = static_cast<std::size_t>(diff_mark_radius(a.width, a.height));
  if (r == 0) return out;
  // The square around each differing pixel: a max filter over the classes,
  // separable (rows, then columns), O(pixels * r) whatever the count.
  std::vector<std::uint8_t> row(w * h, 0), sq(w * h, 0);
  for (std::size_t y = 0; y < h; ++y) {
    for (std::size_t x = 0; x < w; ++x) {
      std::uint8_t m = 0;
      for (std::size_t k = x > r ? x - r : 0; k <= std::min(w - 1, x + r); ++k) m = std::max(m, cls[y * w + k]);
      row[y * w + x] = m;
    }
  }
  for (std::size_t y = 0; y < h; ++y) {
    for (std::size_t x = 0; x < w; ++x) {
      std::uint8_t m = 0;
      for (std::size_t k = y > r ? y - r : 0; k <= std::min(h - 1, y + r); ++k) m = std::max(m, row[k * w + x]);
      sq[y * w + x] = m;
    }
  }
  for (std::size_t i = 0; i < w * h; ++i) {
    if (cls[i] != 0 || sq[i] == 0) continue;  // a differing pixel keeps its own colour
    if (sq[i] == 2) out.rgb[i * 3 + 0] = 200;
    else out.rgb[i * 3 + 2] = 96;
  }
  return out;
}

}  // namespace rt
