#include "core/image/image_thumbnail.h"

#include <algorithm>
#include <cmath>
#include <cstdint>

namespace rt {

Image8 thumbnail(const Image8& src, int max_side) {
  const int longest = std::max(src.width, src.height);
  if (longest <= max_side || src.width <= 0 || src.height <= 0) return src;
  const double scale = static_cast<double>(max_side) / longest;
  Image8 out;
  out.width = std::clamp(static_cast<int>(std::lround(src.width * scale)), 1, max_side);
  out.height = std::clamp(static_cast<int>(std::lround(src.height * scale)), 1, max_side);
  out.rgb.resize(static_cast<std::size_t>(out.width) * out.height * 3);
  const auto sw = static_cast<std::int64_t>(src.width), sh = static_cast<std::int64_t>(src.height);
  for (int y = 0; y < out.height; ++y) {
    // Source rows [y0, y1): every source pixel belongs to exactly one output pixel.
    const std::int64_t y0 = y * sh / out.height, y1 = std::max(y0 + 1, (y + 1) * sh / out.height);
    for (int x = 0; x < out.width; ++x) {
      const std::int64_t x0 = x * sw / out.width, x1 = std::max(x0 + 1, (x + 1) * sw / out.width);
      std::uint64_t sum[3] = {0, 0, 0};
      for (std::int64_t sy = y0; sy < y1; ++sy) {
        const std::uint8_t* p = &src.rgb[static_cast<std::size_t>((sy * sw + x0) * 3)];
        for (std::int64_t sx = x0; sx < x1; ++sx, p += 3) {
          sum[0] += p[0];
          sum[1] += p[1];
          sum[2] += p[2];
        }
      }
      const std::uint64_t n = static_cast<std::uint64_t>((y1 - y0) * (x1 - x0));
      std::uint8_t* o = &out.rgb[(static_cast<std::size_t>(y) * out.width + x) * 3];
      for (int c = 0; c < 3; ++c) o[c] = static_cast<std::uint8_t>((sum[c] + n / 2) / n);
    }
  }
  return out;
}

}  // namespace rt
