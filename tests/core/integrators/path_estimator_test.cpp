// Statistical tests of the path integrator's estimators (issue 13): MIS and
// cosine-only sampling have the same expectation, the error falls like
// 1 / sqrt(n), and the random numbers depend only on (seed, pixel, sample).

#include <cmath>
#include <cstring>

#include <gtest/gtest.h>

#include "tests/core/support/path_test_support.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

// A course scene at a smaller size (same camera and field of view).
Scene small_course_scene(const std::string& name, int width, int height) {
  auto s = load_course_scene(name);
  if (!s) return Scene{};
  s->width = width;
  s->height = height;
  return *s;
}

// Per region of `region` x `region` pixels, the mean radiance of its pixels
// and the variance of that mean (the pixels are independent).
std::vector<MeanEstimate> region_estimates(const Scene& s, bool mis, int samples, int region) {
  const World world(s);
  RenderOptions o;
  o.seed = mis ? 11 : 12;  // independent renders
  PathIntegrator path(world, o);
  path.set_light_sampling(mis);
  std::vector<MeanEstimate> out;
  for (int ry = 0; ry < s.height; ry += region) {
    for (int rx = 0; rx < s.width; rx += region) {
      MeanEstimate sum;
      int pixels = 0;
      for (int y = ry; y < ry + region; ++y) {
        for (int x = rx; x < rx + region; ++x) {
          Moments m;
          trace_pixel(path, s, o.seed, x, y, samples, [&](const glm::vec3& v) { m.add(v); });
          const MeanEstimate e = m.estimate();
          sum.mean += e.mean;
          sum.var_of_mean += e.var_of_mean;
          ++pixels;
        }
      }
      sum.mean /= pixels;
      sum.var_of_mean /= double(pixels) * pixels;
      out.push_back(sum);
    }
  }
  return out;
}

// practice3_2 (a small bright light: where MIS matters most) at 40x30 in
// 10x10 regions: each region's mean by both estimators, 256 samples a
// pixel, agrees within 5 standard errors of the difference (12 regions x 3
// channels: a false failure ~ 2e-5 if both are unbiased). The estimators
// differ in noise, not in mean, and MIS has less of it.
TEST(PathEstimators, mis_and_cosine_agree_in_expectation) {
  const Scene s = small_course_scene("practice3_2", 40, 30);
  ASSERT_EQ(s.integrator, Integrator::path);
  const auto mis = region_estimates(s, true, 256, 10);
  const auto cosine = region_estimates(s, false, 256, 10);
  ASSERT_EQ(mis.size(), cosine.size());
  double var_mis = 0.0, var_cos = 0.0;
  for (std::size_t r = 0; r < mis.size(); ++r) {
    for (int c = 0; c < 3; ++c) {
      const double se = std::sqrt(mis[r].var_of_mean[c] + cosine[r].var_of_mean[c]);
      EXPECT_NEAR(mis[r].mean[c], cosine[r].mean[c], 5.0 * se) << "region " << r << " channel " << c;
      var_mis += mis[r].var_of_mean[c];
      var_cos += cosine[r].var_of_mean[c];
    }
  }
  EXPECT_LT(var_mis, var_cos) << "light sampling should lower the noise of a small light";
}

double rmse(const HdrImage& a, const HdrImage& b) {
  double sum = 0.0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) sum += double(a.rgb[i] - b.rgb[i]) * (a.rgb[i] - b.rgb[i]);
  return std::sqrt(sum / static_cast<double>(a.rgb.size()));
}

// practice3_3 at 32x32: the linear RMSE against a 2048-sample render falls
// by sqrt(4) = 2 per 4x the samples. With the reference's own noise the
// expected ratios are sqrt((1/16 + 1/2048) / (1/64 + 1/2048)) = 1.98 and
// 1.92 (64 -> 256); each RMSE averages 3072 squared errors, whose spread
// (heavy-tailed: a few bright paths) moves a ratio by some per cent, so
// the bounds are [1.6, 2.5].
TEST(PathEstimators, error_falls_like_one_over_sqrt_n) {
  const Scene s = small_course_scene("practice3_3", 32, 32);
  const HdrImage reference = render_path(s, 1, 2048);
  const double e16 = rmse(render_path(s, 2, 16), reference);
  const double e64 = rmse(render_path(s, 3, 64), reference);
  const double e256 = rmse(render_path(s, 4, 256), reference);
  EXPECT_GT(e16 / e64, 1.6) << e16 << " " << e64;
  EXPECT_LT(e16 / e64, 2.5) << e16 << " " << e64;
  EXPECT_GT(e64 / e256, 1.6) << e64 << " " << e256;
  EXPECT_LT(e64 / e256, 2.5) << e64 << " " << e256;
}

// The same seed gives the same floats whatever the threads, tiles and
// passes of the renderer; a different seed, different ones.
TEST(PathEstimators, deterministic_per_seed) {
  const Scene s = small_course_scene("practice3_3", 48, 40);
  const HdrImage one = render_path(s, 5, 16, 1, 32);
  ASSERT_EQ(one.rgb.size(), std::size_t{48} * 40 * 3);
  const auto same = [&](const HdrImage& other) {
    return other.rgb.size() == one.rgb.size() &&
           std::memcmp(one.rgb.data(), other.rgb.data(), one.rgb.size() * sizeof(float)) == 0;
  };
  EXPECT_TRUE(same(render_path(s, 5, 16, 2, 32)));
  EXPECT_TRUE(same(render_path(s, 5, 16, 3, 7)));
  EXPECT_TRUE(same(render_path(s, 5, 16, 2, 16)));
  EXPECT_FALSE(same(render_path(s, 6, 16, 2, 32)));
}

}  // namespace
}  // namespace rt::test
