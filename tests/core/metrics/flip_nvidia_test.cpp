// LDR-FLIP against NVIDIA's own implementation (issue 14): ordinary image
// pairs are regenerated here, in-process, and our mean must lie within 0.002
// of the mean NVIDIA's code gave for the very same pixels.
//
// The pairs are a 256x192 procedural test card (gradients, hard-edged shapes,
// a fine checkerboard, rows of glyph-like 1-pixel strokes) and variants of
// it. Everything is integer arithmetic on a fixed 32-bit generator, so the
// bytes are the same on every platform and compiler; the checksum test below
// pins them, because NVIDIA's figures are only valid for these exact bytes.
//
// To measure NVIDIA's figures again: run this binary with
// RT_FLIP_PAIRS_DIR=<dir> --gtest_filter='FlipNvidia.*', which writes each
// pair as <dir>/<name>.ref.png and <dir>/<name>.test.png, and feed those to
// NVIDIA's LDR-FLIP (default parameters, sRGB input) built outside the
// project.

#include <algorithm>
#include <array>
#include <cstdint>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "core/metrics/flip.h"
#include "core/image/image_io.h"

namespace rt::test {
namespace {

constexpr int kWidth = 256;
constexpr int kHeight = 192;

// xorshift32 (Marsaglia): fixed, portable, no std distribution in between.
struct Xorshift32 {
  std::uint32_t state;
  std::uint32_t next() {
    state ^= state << 13;
    state ^= state >> 17;
    state ^= state << 5;
    return state;
  }
};

std::uint8_t to_byte(int v) { return static_cast<std::uint8_t>(std::clamp(v, 0, 255)); }

struct Canvas {
  Image8 img{kWidth, kHeight, std::vector<std::uint8_t>(std::size_t{kWidth} * kHeight * 3)};
  void set(int x, int y, int r, int g, int b) {
    const std::size_t i = (static_cast<std::size_t>(y) * kWidth + static_cast<std::size_t>(x)) * 3;
    img.rgb[i] = to_byte(r);
    img.rgb[i + 1] = to_byte(g);
    img.rgb[i + 2] = to_byte(b);
  }
};

// The reference: a test card with smooth gradients (colour error), hard
// edges and a disc (edge features), a 2-pixel checkerboard and glyph rows
// (point features, text-like detail).
Image8 test_card() {
  Canvas c;
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) c.set(x, y, x * 255 / (kWidth - 1), y * 255 / (kHeight - 1), 96 + (x + y) / 8);
  // Solid rectangles in saturated colours.
  const std::array<std::array<int, 7>, 4> rects{{{12, 10, 70, 60, 230, 30, 30},
                                                 {84, 14, 140, 52, 20, 180, 40},
                                                 {150, 8, 244, 40, 30, 40, 220},
                                                 {200, 48, 248, 96, 250, 250, 250}}};
  for (const auto& r : rects)
    for (int y = r[1]; y < r[3]; ++y)
      for (int x = r[0]; x < r[2]; ++x) c.set(x, y, r[4], r[5], r[6]);
  // A dark disc, radius 28, centred at (60, 130).
  for (int y = 100; y < 160; ++y)
    for (int x = 30; x < 90; ++x)
      if ((x - 60) * (x - 60) + (y - 130) * (y - 130) <= 28 * 28) c.set(x, y, 20, 20, 40);
  // A 2-pixel black/white checkerboard.
  for (int y = 110; y < 150; ++y)
    for (int x = 100; x < 140; ++x) {
      const int v = ((x / 2 + y / 2) % 2) != 0 ? 255 : 0;
      c.set(x, y, v, v, v);
    }
  // "Text": a light band with three rows of 5x7 glyphs whose strokes come
  // from a fixed bit stream, dark 1-pixel strokes on off-white.
  for (int y = 158; y < 190; ++y)
    for (int x = 96; x < 252; ++x) c.set(x, y, 240, 236, 224);
  Xorshift32 bits{0x1234567u};
  for (int row = 0; row < 3; ++row)
    for (int glyph = 0; glyph < 24; ++glyph) {
      const std::uint32_t pattern = bits.next();
      for (int gy = 0; gy < 7; ++gy)
        for (int gx = 0; gx < 5; ++gx)
          if ((pattern >> ((gy * 5 + gx) % 32) & 1u) != 0) c.set(100 + glyph * 6 + gx, 160 + row * 10 + gy, 30, 30, 50);
    }
  return c.img;
}

// An unrelated image: concentric rings and diagonal stripes in another palette.
Image8 unrelated() {
  Canvas c;
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x) {
      const int dx = x - 170, dy = y - 70;
      const int ring = ((dx * dx + dy * dy) / 180) % 2;
      const int stripe = ((x + 2 * y) / 12) % 3;
      c.set(x, y, ring != 0 ? 200 : 60, 40 + stripe * 80, 255 - y);
    }
  return c.img;
}

// Per-channel noise, approximately Gaussian (sum of four uniforms on
// [-16, 16) each: sigma ~ 18.5 levels), from a fixed seed.
Image8 with_noise(const Image8& src) {
  Image8 out = src;
  Xorshift32 rng{0xC0FFEEu};
  for (auto& v : out.rgb) {
    int n = 0;
    for (int k = 0; k < 4; ++k) n += static_cast<int>(rng.next() >> 27) - 16;
    v = to_byte(v + n);
  }
  return out;
}

// 3x3 box blur with clamped borders, rounded to nearest.
Image8 blurred(const Image8& src) {
  Image8 out = src;
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x)
      for (int ch = 0; ch < 3; ++ch) {
        int sum = 0;
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int sx = std::clamp(x + dx, 0, kWidth - 1), sy = std::clamp(y + dy, 0, kHeight - 1);
            sum += src.rgb[(static_cast<std::size_t>(sy) * kWidth + static_cast<std::size_t>(sx)) * 3 +
                           static_cast<std::size_t>(ch)];
          }
        out.rgb[(static_cast<std::size_t>(y) * kWidth + static_cast<std::size_t>(x)) * 3 + static_cast<std::size_t>(ch)] =
            static_cast<std::uint8_t>((sum + 4) / 9);
      }
  return out;
}

// Content moved one pixel right; the first column repeats.
Image8 shifted_right(const Image8& src) {
  Image8 out = src;
  for (int y = 0; y < kHeight; ++y)
    for (int x = 0; x < kWidth; ++x)
      for (int ch = 0; ch < 3; ++ch) {
        const int sx = std::max(0, x - 1);
        out.rgb[(static_cast<std::size_t>(y) * kWidth + static_cast<std::size_t>(x)) * 3 + static_cast<std::size_t>(ch)] =
            src.rgb[(static_cast<std::size_t>(y) * kWidth + static_cast<std::size_t>(sx)) * 3 + static_cast<std::size_t>(ch)];
      }
  return out;
}

// Every 8-bit sRGB value scaled by percent / 100, rounded, clamped.
Image8 scaled(const Image8& src, int percent) {
  Image8 out = src;
  for (auto& v : out.rgb) v = to_byte((v * percent + 50) / 100);
  return out;
}

struct Pair {
  std::string name;
  Image8 reference, test;
  std::uint64_t test_fnv1a;  // the test image's bytes those figures are for
  // NVIDIA's LDR-FLIP mean (its float pooling, as its tool prints it) and
  // weighted median (pooling::getPercentile(0.5, true)) for these bytes.
  double nvidia_mean, nvidia_weighted_median;
};

// NVIDIA's figures: measured with NVlabs/flip commit
// c9d0dd1b2c5b626c69b16b6615d7d7f2dec92755, flip_evaluator/cpp/FLIP.h (with
// flip_evaluator/cpp/tool/pooling.h), on 2026-12-21, by building its CPU code
// beside the project (never part of it) with a small driver that loads both
// PNGs written by this file as sRGB, calls FLIP::evaluate(..., useHDR=false,
// default Parameters: 67.0206 ppd) and prints its pooling's mean and weighted
// median. Data, not code. (At that measurement NVIDIA's per-pixel error maps
// of these pairs were bit-identical to ours; the means differ by up to 4e-6
// only because NVIDIA's pooling sums in float.)
std::vector<Pair> pairs() {
  const Image8 ref = test_card();
  return {
      {"identical", ref, ref, 0xee99827ba2c116a1ull, 0.0, 0.0},
      {"noise", ref, with_noise(ref), 0x24616bdc5685808cull, 0.142408, 0.161204},
      {"blur", ref, blurred(ref), 0x30679e4fe3cca7fcull, 0.086326, 0.348353},
      {"shift1px", ref, shifted_right(ref), 0x161f23e7feedaafdull, 0.062364, 0.199620},
      {"bright+5", ref, scaled(ref, 105), 0x1ce0f16b7387e2b3ull, 0.172647, 0.196049},
      {"bright-5", ref, scaled(ref, 95), 0x2688596d76052f7dull, 0.183939, 0.202031},
      {"unrelated", ref, unrelated(), 0xcdb3592400317005ull, 0.859085, 0.926488},
  };
}

// FNV-1a over the bytes: the pairs must be the ones NVIDIA's figures are for.
std::uint64_t fnv1a(const Image8& img) {
  std::uint64_t h = 0xcbf29ce484222325ull;
  for (std::uint8_t b : img.rgb) h = (h ^ b) * 0x100000001b3ull;
  return h;
}

TEST(FlipNvidia, PairsAreTheMeasuredBytes) {
  const std::vector<Pair> ps = pairs();
  if (const char* dir = std::getenv("RT_FLIP_PAIRS_DIR")) {
    for (const Pair& p : ps) {
      for (const auto& [suffix, img] : {std::pair{".ref.png", &p.reference}, std::pair{".test.png", &p.test}}) {
        std::ofstream out(std::filesystem::path(dir) / (p.name + suffix), std::ios::binary | std::ios::trunc);
        const std::string png = encode_png(*img);
        out.write(png.data(), static_cast<std::streamsize>(png.size()));
        ASSERT_TRUE(out) << "cannot write " << dir << "/" << p.name << suffix;
      }
    }
  }
  // The reference is the identical pair's test image.
  for (const Pair& p : ps) {
    EXPECT_EQ(fnv1a(p.reference), ps.front().test_fnv1a) << p.name;
    EXPECT_EQ(fnv1a(p.test), p.test_fnv1a) << p.name << ": the generator changed, so NVIDIA's figures must be "
                                                         "measured again (see the top of this file)";
  }
}

TEST(FlipNvidia, MeanAndWeightedMedianAgreeWithNvidia) {
  for (const Pair& p : pairs()) {
    const FlipResult r = flip(p.reference, p.test);
    EXPECT_NEAR(r.mean, p.nvidia_mean, 0.002) << p.name;
    EXPECT_NEAR(r.weighted_median, p.nvidia_weighted_median, 0.002) << p.name;
  }
}

}  // namespace
}  // namespace rt::test
