// The variance of the pixel mean that render() returns beside the image
// (issue 13 item 4, core/render/pixel_variance.h).
//
// A flat pixel (every sample the same radiance) has variance ~0. A noisy
// path-traced pixel's reported variance must match the spread of its mean
// over independent seeds. With S seeds and the true variance sigma^2 of a
// pixel's mean, (S - 1) v_seeds / sigma^2 is chi-square with S - 1 degrees
// of freedom (the means of 64 bounded samples are close to normal); pooled
// over P pixels the ratio R = mean_p v_seeds,p / sigma^2_p is
// chi^2_{P(S-1)} / (P(S-1)): mean 1, standard deviation sqrt(2 / (P(S-1))).
// sigma^2_p is estimated by the average of the S reported variances (relative
// error ~ sqrt(2 / (S n)) for near-normal samples, a little more for skewed
// ones), so the test allows 5 standard deviations of R plus 0.05 for that
// estimate. A variance of one sample rather than of the mean would make R
// ~ 1/64, a missing 1/n in the other direction ~ 64.

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <vector>

#include <gtest/gtest.h>

#include "core/metrics/noise_compare.h"
#include "core/render/pixel_variance.h"
#include "tests/core/support/path_test_support.h"

namespace rt::test {
namespace {

Object plane(const glm::vec3& normal, const glm::vec3& position, const glm::vec3& color, const glm::vec3& emission) {
  Object o;
  o.shape = ShapeType::plane;
  o.size = normal;
  o.position = position;
  o.color = color;
  o.emission = emission;
  return o;
}

// A diffuse floor under a uniform sky, a sphere above it: the camera looks
// down at the floor around the sphere's foot, where a bounce finds the sky
// or the sphere at random (bounded radiance, no fireflies).
Scene occlusion_scene(int size) {
  Scene s;
  s.width = size;
  s.height = size;
  s.integrator = Integrator::path;
  s.ray_depth = 3;
  s.background = glm::vec3(1.0f);
  s.camera.position = glm::vec3(0.0f, 3.0f, 0.0f);
  s.camera.forward = glm::vec3(0.0f, -1.0f, 0.0f);
  s.camera.up = glm::vec3(0.0f, 0.0f, -1.0f);
  s.camera.right = glm::vec3(1.0f, 0.0f, 0.0f);
  s.camera.fov_x = 0.3f;
  s.objects.push_back(plane({0.0f, 1.0f, 0.0f}, glm::vec3(0.0f), glm::vec3(0.8f), glm::vec3(0.0f)));
  Object ball;
  ball.shape = ShapeType::ellipsoid;
  ball.size = glm::vec3(0.5f);
  ball.position = glm::vec3(0.6f, 0.5f, 0.0f);  // off the view axis: the camera sees the floor beside it
  ball.color = glm::vec3(0.2f);
  s.objects.push_back(ball);
  return s;
}

HdrImage render_with_variance(Scene s, int samples, std::uint64_t seed, HdrImage& variance, int threads = 1,
                              int tile = 32, bool passes = false) {
  s.samples = samples;
  RenderOptions o;
  o.seed = seed;
  o.threads = threads;
  o.tile_size = tile;
  PassFn on_pass;
  if (passes) on_pass = [](const PassInfo&, const HdrImage&) {};
  return render(s, o, {.on_pass = on_pass, .variance = &variance});
}

SampleMoments moments_of(const std::vector<float>& xs) {
  SampleMoments m{};
  for (std::size_t i = 0; i < xs.size(); ++i) add_sample(m, xs[i], static_cast<int>(i) + 1);
  return m;
}

TEST(PixelVariance, FormulaOfTheMean) {
  // Samples 1, 2, 3, 4: sample variance 5/3, of the mean 5/12.
  EXPECT_FLOAT_EQ(variance_of_mean(moments_of({1.0f, 2.0f, 3.0f, 4.0f}), 4), 5.0f / 12.0f);
  EXPECT_EQ(variance_of_mean(moments_of({2.0f, 2.0f, 2.0f, 2.0f}), 4), 0.0f);  // all 2: exactly 0
  EXPECT_EQ(variance_of_mean(SampleMoments{0.1, -1e-18}, 3), 0.0f);          // a rounding below 0 clamps
  EXPECT_EQ(variance_of_mean(SampleMoments{0.1, std::nan("")}, 3), 0.0f);
  // Sample 1 starts over: a buffer reused for the next render needs no clearing.
  SampleMoments m = moments_of({5.0f, 9.0f});
  add_sample(m, 1.0f, 1);
  add_sample(m, 3.0f, 2);
  EXPECT_FLOAT_EQ(variance_of_mean(m, 2), 1.0f);  // samples 1, 3: sample variance 2, of the mean 1
}

// A quiet bright pixel at thousands of samples (issue 30 item 8): 4096
// samples 1000 +- a, a = 2^-7, alternating, so the sample mean is exactly
// 1000 and the unbiased sample variance a^2 n / (n - 1): the variance of the
// mean is a^2 / (n - 1) = 2^-14 / 4095 ~ 1.49e-8. Every sample is exact in
// float (a float's spacing at 1000 is 2^-14).
//
// Float sums cannot see it: sum ~ 4.1e6 has a spacing of 0.25 > a, and
// sum_sq ~ 4.1e9 one of 512, so sum_sq - sum^2 / n is pure rounding
// (hundreds, or clamped to 0) where the sum of squared deviations is
// n a^2 = 0.25.
//
// Welford in double: each update rounds the running mean (~1000) by at most
// 2^-53 * 1000 ~ 1.1e-13, which biases M2 by n * (1.1e-13)^2, nothing, and
// each M2 increment (~a^2 = 6.1e-5) by a relative 2^-52 or so; over n = 4096
// updates M2 is within a relative ~4096 * 2^-52 ~ 1e-12. The result is then
// rounded to float (relative 2^-24 ~ 6e-8): a relative tolerance of 1e-6
// covers both with a margin of 10x and is far below what float sums give.
TEST(PixelVariance, QuietBrightPixelAtThousandsOfSamples) {
  constexpr int n = 4096;
  constexpr float a = 1.0f / 128.0f;
  std::vector<float> xs(n);
  for (int i = 0; i < n; ++i) xs[static_cast<std::size_t>(i)] = 1000.0f + (i % 2 == 0 ? a : -a);
  const double expected = static_cast<double>(a) * a / (n - 1);
  const double tolerance = 1e-6 * expected;

  EXPECT_NEAR(variance_of_mean(moments_of(xs), n), expected, tolerance);

  // What the float sums the renderer kept before gave, for the record: not
  // within the tolerance (0 or wildly off).
  float sum = 0.0f, sum_sq = 0.0f;
  for (float x : xs) {
    sum += x;
    sum_sq += x * x;
  }
  const double centred = static_cast<double>(sum_sq) - static_cast<double>(sum) * sum / n;
  const double float_estimate = centred > 0.0 ? centred / ((n - 1.0) * n) : 0.0;
  EXPECT_GT(std::abs(float_estimate - expected), 100.0 * tolerance) << float_estimate;
}

// The renderer's variance image is the moments' (not float sums of squares):
// an empty path scene at 4096 samples in passes, every sample the
// background (1000, 0.5, 3) exactly, has a variance of exactly 0 (float sums
// of 1000^2 leave rounding past 1073 samples), and its mean is the background.
TEST(PixelVariance, RendererUsesTheMoments) {
  Scene s = occlusion_scene(4);
  s.objects.clear();
  s.background = glm::vec3(1000.0f, 0.5f, 3.0f);
  HdrImage var;
  const HdrImage img = render_with_variance(s, 4096, 1, var, 2, 2, true);
  ASSERT_EQ(var.rgb.size(), img.rgb.size());
  for (std::size_t i = 0; i < var.rgb.size(); ++i) {
    EXPECT_EQ(var.rgb[i], 0.0f) << i;
    EXPECT_EQ(img.rgb[i], s.background[static_cast<int>(i % 3)]) << i;
  }
}

TEST(PixelVariance, OneSampleHasNone) {
  HdrImage var;
  var.width = 7;
  const HdrImage img = render_with_variance(occlusion_scene(8), 1, 0, var);
  EXPECT_EQ(img.width, 8);
  EXPECT_EQ(var.width, 0);
  EXPECT_TRUE(var.rgb.empty());
}

TEST(PixelVariance, FlatLitPlaneIsZero) {
  // An emitting black plane fills the view: every sample of every pixel is
  // its emission (the black surface ends the path), so the variance is 0 up
  // to the float rounding of the sums.
  Scene s = occlusion_scene(16);
  s.objects.clear();
  s.objects.push_back(plane({0.0f, 1.0f, 0.0f}, glm::vec3(0.0f), glm::vec3(0.0f), glm::vec3(0.7f, 0.3f, 0.1f)));
  HdrImage var;
  const HdrImage img = render_with_variance(s, 16, 3, var);
  ASSERT_EQ(var.width, 16);
  ASSERT_EQ(var.rgb.size(), img.rgb.size());
  // The float sums round by ~1e-7 relative per addition, which leaves at most
  // ~1e-8 mean^2 in the variance of the mean of 16; real noise (the
  // occlusion scene) is ~1e-4 mean^2 and more.
  auto expect_flat = [](const HdrImage& image, const HdrImage& variance) {
    for (std::size_t i = 0; i < variance.rgb.size(); ++i) {
      const float m = image.rgb[i];
      ASSERT_LE(variance.rgb[i], 1e-7f * m * m) << "float " << i;
    }
  };
  expect_flat(img, var);

  // Whitted: a plane facing the camera under a directional light is lit the
  // same at every point of every pixel.
  Scene w = s;
  w.integrator = Integrator::whitted;
  w.objects[0].color = glm::vec3(0.5f);
  w.objects[0].emission = glm::vec3(0.0f);
  Light l;
  l.intensity = glm::vec3(1.0f);
  l.direction = glm::vec3(0.0f, 1.0f, 0.0f);
  w.lights.push_back(l);
  const HdrImage wimg = render_with_variance(w, 16, 3, var);
  ASSERT_EQ(var.width, 16);
  EXPECT_GT(wimg.rgb[0], 0.1f);
  expect_flat(wimg, var);
}

TEST(PixelVariance, MatchesTheSpreadOfIndependentSeeds) {
  constexpr int kSize = 8, kSamples = 64, kSeeds = 32;
  const Scene s = occlusion_scene(kSize);
  const std::size_t pixels = static_cast<std::size_t>(kSize) * kSize;
  std::vector<double> sum(pixels, 0.0), sum_sq(pixels, 0.0), reported(pixels, 0.0);
  for (int seed = 0; seed < kSeeds; ++seed) {
    HdrImage var;
    const HdrImage img = render_with_variance(s, kSamples, 1000 + static_cast<std::uint64_t>(seed), var);
    ASSERT_EQ(var.rgb.size(), img.rgb.size());
    for (std::size_t p = 0; p < pixels; ++p) {
      const double m = img.rgb[p * 3];  // the red channel: the grey scene's channels are one
      sum[p] += m;
      sum_sq[p] += m * m;
      reported[p] += var.rgb[p * 3];
    }
  }
  double ratio = 0.0;
  int counted = 0;
  for (std::size_t p = 0; p < pixels; ++p) {
    const double mean = sum[p] / kSeeds;
    const double spread = (sum_sq[p] - kSeeds * mean * mean) / (kSeeds - 1);
    const double sigma2 = reported[p] / kSeeds;
    ASSERT_GT(sigma2, 0.0) << "pixel " << p << ": the scene is meant to be noisy everywhere";
    ratio += spread / sigma2;
    ++counted;
  }
  ratio /= counted;
  std::printf("[ info ] pooled spread / reported variance %.4f over %d pixels\n", ratio, counted);
  const double sd = std::sqrt(2.0 / (counted * (kSeeds - 1)));
  EXPECT_NEAR(ratio, 1.0, 5.0 * sd + 0.05) << "pooled spread / reported variance over " << counted << " pixels";
}

TEST(PixelVariance, SameBytesForThreadsTilesAndPasses) {
  const Scene s = occlusion_scene(24);
  HdrImage a, b, c;
  const HdrImage ia = render_with_variance(s, 16, 5, a, 1, 32, false);
  const HdrImage ib = render_with_variance(s, 16, 5, b, 2, 7, false);
  const HdrImage ic = render_with_variance(s, 16, 5, c, 2, 5, true);
  ASSERT_EQ(a.rgb.size(), 24u * 24u * 3u);
  EXPECT_TRUE(a.rgb == b.rgb);
  EXPECT_TRUE(a.rgb == c.rgb);
  EXPECT_TRUE(ia.rgb == ib.rgb);
  EXPECT_TRUE(ia.rgb == ic.rgb);
  // And the image is that of a render that did not ask for the variance.
  const HdrImage plain = render_path(s, 5, 16, 2, 32);
  EXPECT_TRUE(plain.rgb == ia.rgb);
}

// core/metrics/noise_compare.h on images made by hand: identical images differ in
// no block; a uniform shift of 1 level is a bias of 1 and, with a reference
// free of noise, every block channel over (a block mean's rounding noise is
// sqrt(2 * 64 / 12) / 64 ~ 0.05 levels, k = 4 allows 0.2); the same shift
// hides in a reference whose noise is a few levels a pixel.
TEST(NoiseCompare, BiasAndBlocksOverFollowTheNoise) {
  constexpr int kW = 16, kH = 16;
  HdrImage mean, quiet, noisy;
  for (HdrImage* m : {&mean, &quiet, &noisy}) {
    m->width = kW;
    m->height = kH;
    m->rgb.assign(kW * kH * 3, 0.0f);
  }
  std::fill(mean.rgb.begin(), mean.rgb.end(), 0.18f);   // mid grey: ~100 levels after the tone map
  std::fill(noisy.rgb.begin(), noisy.rgb.end(), 0.0004f);  // sd 0.02: ~3 levels a pixel there
  const Image8 ref = to_8bit(mean, Integrator::path);
  Image8 up = ref;
  for (auto& v : up.rgb) v = static_cast<std::uint8_t>(v + 1);

  const NoiseCompareResult same = compare_with_noise(ref, ref, mean, quiet, Integrator::path, 4.0);
  EXPECT_EQ(same.blocks, 4 * 3);
  EXPECT_EQ(same.blocks_over, 0);
  EXPECT_EQ(same.block_mad, 0.0);
  EXPECT_EQ(same.bias[0], 0.0);

  const NoiseCompareResult shifted = compare_with_noise(up, ref, mean, quiet, Integrator::path, 4.0);
  EXPECT_DOUBLE_EQ(shifted.bias[1], 1.0);
  EXPECT_DOUBLE_EQ(shifted.block_mad, 1.0);
  EXPECT_EQ(shifted.blocks_over, shifted.blocks);
  EXPECT_NEAR(shifted.noise_block_mad, std::sqrt(2.0 / 3.14159265358979) * std::sqrt(2.0 * 64 / 12) / 64, 1e-6);

  const NoiseCompareResult hidden = compare_with_noise(up, ref, mean, noisy, Integrator::path, 4.0);
  EXPECT_EQ(hidden.blocks_over, 0);
  EXPECT_GT(hidden.noise_block_mad, 0.3);
}

}  // namespace
}  // namespace rt::test
