// png_filter_rows (SSE2 costs) against the plain per-byte rule it replaced,
// on images whose rows make either filter win, tie, or wrap bytes around.

#include <cstdint>
#include <cstdlib>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/image/png_filter.h"

namespace rt::test {
namespace {

// The rule written out byte by byte: Sub or Up by the smaller sum of
// |residual| as signed bytes, Sub on a tie and for the first row.
std::vector<std::uint8_t> reference_filter(const std::vector<std::uint8_t>& rgb, std::size_t w, std::size_t h) {
  const std::size_t stride = w * 3;
  std::vector<std::uint8_t> out((stride + 1) * h);
  for (std::size_t y = 0; y < h; ++y) {
    const std::uint8_t* row = rgb.data() + y * stride;
    const std::uint8_t* prev = y > 0 ? row - stride : nullptr;
    std::uint64_t sub_cost = 0, up_cost = 0;
    for (std::size_t i = 0; i < stride; ++i) {
      sub_cost += static_cast<std::uint64_t>(std::abs(static_cast<int>(static_cast<std::int8_t>(row[i] - (i >= 3 ? row[i - 3] : 0)))));
      if (prev != nullptr) {
        up_cost += static_cast<std::uint64_t>(std::abs(static_cast<int>(static_cast<std::int8_t>(row[i] - prev[i]))));
      }
    }
    const bool up = prev != nullptr && up_cost < sub_cost;
    std::uint8_t* o = out.data() + y * (stride + 1);
    o[0] = up ? 2 : 1;
    for (std::size_t i = 0; i < stride; ++i) {
      o[1 + i] = static_cast<std::uint8_t>(row[i] - (up ? prev[i] : (i >= 3 ? row[i - 3] : 0)));
    }
  }
  return out;
}

TEST(PngFilter, equals_the_per_byte_rule) {
  std::mt19937 gen(1215);
  int ups = 0, subs = 0;
  for (const std::size_t w : {1u, 2u, 5u, 6u, 11u, 16u, 17u, 64u, 333u}) {
    for (int kind = 0; kind < 4; ++kind) {
      const std::size_t h = 9;
      std::vector<std::uint8_t> rgb(w * 3 * h);
      for (std::size_t y = 0; y < h; ++y) {
        for (std::size_t i = 0; i < w * 3; ++i) {
          std::uint8_t v = 0;
          switch (kind) {
            case 0: v = static_cast<std::uint8_t>(gen()); break;                       // noise, wraps
            case 1: v = static_cast<std::uint8_t>(i * 7 + (gen() & 3)); break;         // vertical stripes: Up wins
            case 2: v = static_cast<std::uint8_t>(y * 40 + (gen() & 1)); break;        // horizontal bands: Sub wins
            default: v = static_cast<std::uint8_t>((i % 3) * 100 + (y % 2) * 128); break;  // exact costs, ties
          }
          rgb[y * w * 3 + i] = v;
        }
      }
      const std::vector<std::uint8_t> expected = reference_filter(rgb, w, h);
      std::vector<std::uint8_t> actual(expected.size(), 0xAA);
      png_filter_rows(rgb.data(), w, h, actual.data());
      ASSERT_EQ(actual, expected) << "width " << w << ", kind " << kind;
      for (std::size_t y = 0; y < h; ++y) (expected[y * (w * 3 + 1)] == 2 ? ups : subs) += 1;
    }
  }
  EXPECT_GT(ups, 20) << "the images should make Up win on some rows";
  EXPECT_GT(subs, 20);
}

}  // namespace
}  // namespace rt::test
