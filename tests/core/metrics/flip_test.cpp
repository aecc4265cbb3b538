// LDR-FLIP: its properties, the analytic value for flat images, and the
// figures NVIDIA publishes.

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <random>

#include <gtest/gtest.h>

#include "core/metrics/flip.h"

namespace rt::test {
namespace {

Image8 flat(int w, int h, std::uint8_t r, std::uint8_t g, std::uint8_t b) {
  Image8 img{w, h, std::vector<std::uint8_t>(static_cast<std::size_t>(w) * h * 3)};
  for (std::size_t i = 0; i < img.rgb.size(); i += 3) {
    img.rgb[i] = r;
    img.rgb[i + 1] = g;
    img.rgb[i + 2] = b;
  }
  return img;
}

Image8 noise(int w, int h, std::uint32_t seed) {
  std::mt19937 gen(seed);
  Image8 img{w, h, std::vector<std::uint8_t>(static_cast<std::size_t>(w) * h * 3)};
  for (auto& v : img.rgb) v = static_cast<std::uint8_t>(gen() & 0xff);
  return img;
}

// Black left of column `edge`, white from it on.
Image8 edge_image(int w, int h, int edge) {
  Image8 img = flat(w, h, 0, 0, 0);
  for (int y = 0; y < h; ++y)
    for (int x = edge; x < w; ++x)
      for (int c = 0; c < 3; ++c) img.rgb[(static_cast<std::size_t>(y) * w + x) * 3 + c] = 255;
  return img;
}

// The paper's colour pipeline for two flat images, written independently in
// double: filtering a flat image changes nothing and it has no features, so
// FLIP is the remapped HyAB^0.7 of the Hunt-adjusted CIELab colours.
double flat_flip(std::array<int, 3> a, std::array<int, 3> b) {
  auto lin = [](int v) {
    const double c = v / 255.0;
    return c <= 0.04045 ? c / 12.92 : std::pow((c + 0.055) / 1.055, 2.4);
  };
  auto lab = [](double r, double g, double bl) {
    // sRGB -> XYZ (D65), XYZ / white, CIELab, Hunt.
    // The sRGB matrix derived exactly from its primaries and D65.
    const double X = (10135552.0 * r + 8788810.0 * g + 4435075.0 * bl) / 24577794.0;
    const double Y = (2613072.0 * r + 8788810.0 * g + 887015.0 * bl) / 12288897.0;
    const double Z = (1425312.0 * r + 8788810.0 * g + 70074185.0 * bl) / 73733382.0;
    auto f = [](double t) {
      const double d = 6.0 / 29.0;
      return t > d * d * d ? std::cbrt(t) : t / (3 * d * d) + 4.0 / 29.0;
    };
    const double fx = f(X / 0.950428545), fy = f(Y), fz = f(Z / 1.088900371);
    const double L = 116 * fy - 16;
    return std::array<double, 3>{L, 0.01 * L * 500 * (fx - fy), 0.01 * L * 200 * (fy - fz)};
  };
  auto hyab = [](std::array<double, 3> p, std::array<double, 3> q) {
    return std::fabs(p[0] - q[0]) + std::hypot(p[1] - q[1], p[2] - q[2]);
  };
  const double cmax = std::pow(hyab(lab(0, 1, 0), lab(0, 0, 1)), 0.7);
  const double d = std::pow(hyab(lab(lin(a[0]), lin(a[1]), lin(a[2])), lab(lin(b[0]), lin(b[1]), lin(b[2]))), 0.7);
  const double pc = 0.4 * cmax;
  return d < pc ? d * 0.95 / pc : 0.95 + (d - pc) / (cmax - pc) * 0.05;
}

TEST(Flip, DefaultViewingConditionsAre67PixelsPerDegree) {
  // NVIDIA's FLIP README and tool: 0.7 m, 0.7 m wide, 3840 px -> "67 PPD"
  // (its test output is named flip.reference.test.67ppd.ldr.png); the paper
  // gives 67.0206.
  EXPECT_NEAR(flip_default_ppd(), 67.0206, 5e-5);
  EXPECT_NEAR(flip_ppd(0.7, 3840, 0.7), flip_default_ppd(), 1e-12);
}

TEST(Flip, IdenticalImagesScoreZero) {
  const Image8 a = noise(48, 32, 1);
  const FlipResult r = flip(a, a);
  ASSERT_EQ(r.error.size(), 48u * 32u);
  EXPECT_EQ(r.mean, 0.0);
  EXPECT_EQ(r.max, 0.0);
  EXPECT_EQ(r.weighted_median, 0.0);
}

TEST(Flip, ErrorsLieInZeroToOne) {
  for (std::uint32_t seed = 0; seed < 4; ++seed) {
    const FlipResult r = flip(noise(40, 30, seed), noise(40, 30, seed + 100));
    for (float e : r.error) {
      ASSERT_GE(e, 0.0f);
      ASSERT_LE(e, 1.0f);
    }
    EXPECT_GT(r.mean, 0.1) << "unrelated noise images differ visibly";
  }
  const FlipResult bw = flip(flat(8, 8, 0, 0, 0), flat(8, 8, 255, 255, 255));
  EXPECT_LE(bw.max, 1.0);
}

TEST(Flip, FlatImagesMatchThePapersColourPipeline) {
  // Tolerance: the implementation works in float (as NVIDIA's does); 2e-4
  // covers float rounding through the cube roots and powers.
  const std::array<std::array<int, 3>, 4> pairs[] = {{{{0, 0, 0}, {255, 255, 255}}},
                                                      {{{128, 128, 128}, {120, 130, 140}}},
                                                      {{{200, 30, 40}, {190, 40, 60}}},
                                                      {{{10, 200, 90}, {10, 200, 90}}}};
  for (const auto& p : pairs) {
    const Image8 a = flat(24, 24, std::uint8_t(p[0][0]), std::uint8_t(p[0][1]), std::uint8_t(p[0][2]));
    const Image8 b = flat(24, 24, std::uint8_t(p[1][0]), std::uint8_t(p[1][1]), std::uint8_t(p[1][2]));
    const double expected = flat_flip(p[0], p[1]);
    const FlipResult r = flip(a, b);
    EXPECT_NEAR(r.mean, expected, 2e-4) << p[0][0] << "," << p[0][1] << "," << p[0][2];
    EXPECT_NEAR(r.max, expected, 2e-4);
  }
}

TEST(Flip, OnePixelEdgeShiftScoresAboveTinyBrightnessChange) {
  const Image8 ref = edge_image(64, 48, 32);
  const Image8 shifted = edge_image(64, 48, 33);
  Image8 brighter = ref;
  for (auto& v : brighter.rgb) v = static_cast<std::uint8_t>(std::min(255, v + 2));
  const FlipResult shift = flip(ref, shifted);
  const FlipResult bright = flip(ref, brighter);
  EXPECT_GT(shift.max, 0.5) << "a moved black/white edge is plainly visible";
  EXPECT_GT(shift.max, 10 * bright.max);
  // The shift touches a few columns; its weighted median sits at the edge.
  EXPECT_GT(shift.weighted_median, bright.weighted_median);
}

TEST(Flip, WeightedPercentileWeighsEachErrorByItself) {
  // Total 1.0: 0.1 + 0.2 = 0.3 <= 0.5 < 0.6 = 0.1 + 0.2 + 0.3.
  EXPECT_DOUBLE_EQ(flip_weighted_percentile({0.4f, 0.1f, 0.3f, 0.2f}, 0.5), double(0.3f));
  EXPECT_DOUBLE_EQ(flip_weighted_percentile({0.4f, 0.1f, 0.3f, 0.2f}, 0.05), double(0.1f));
  EXPECT_EQ(flip_weighted_percentile({0.0f, 0.0f}, 0.5), 0.0);
  EXPECT_EQ(flip_weighted_percentile({}, 0.5), 0.0);
}

TEST(Flip, MagmaMapRunsFromNearBlackToPaleYellow) {
  FlipResult r;
  r.width = 3;
  r.height = 1;
  r.error = {0.0f, 0.5f, 1.0f};
  const Image8 m = flip_magma(r);
  ASSERT_EQ(m.rgb.size(), 9u);
  // matplotlib's magma: entry 0 (0.001462, 0.000466, 0.013866), entry 255
  // (0.987053, 0.991438, 0.749504).
  EXPECT_EQ(m.rgb[0], 0);
  EXPECT_EQ(m.rgb[2], 4);
  EXPECT_EQ(m.rgb[6], 252);
  EXPECT_EQ(m.rgb[7], 253);
  EXPECT_EQ(m.rgb[8], 191);
  // The middle is magenta-red: red well above green.
  EXPECT_GT(m.rgb[3], 2 * m.rgb[4]);
}

TEST(Flip, MismatchedOrEmptyInputGivesAnEmptyMap) {
  EXPECT_TRUE(flip(flat(4, 4, 0, 0, 0), flat(5, 4, 0, 0, 0)).error.empty());
  EXPECT_TRUE(flip(Image8{}, Image8{}).error.empty());
}

}  // namespace
}  // namespace rt::test
