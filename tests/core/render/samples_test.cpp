// Samples per pixel (SCENE.md §7, issue 12): the sampler, the pass schedule,
// determinism of multi-sample renders across threads, tiles and passes, and
// anti-aliased edges converging as samples grow.

#include <algorithm>
#include <climits>
#include <cmath>
#include <cstring>
#include <mutex>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/image/image_io.h"
#include "core/render/pass_schedule.h"
#include "core/render/renderer.h"
#include "core/sampling/sampler.h"
#include "core/accel/world.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

bool same_bits(const HdrImage& a, const HdrImage& b) {
  return a.width == b.width && a.height == b.height && a.rgb.size() == b.rgb.size() &&
         std::memcmp(a.rgb.data(), b.rgb.data(), a.rgb.size() * sizeof(float)) == 0;
}

// A course scene at a smaller resolution (the same view): multi-sample
// renders of the full 1920x1080 practice2 would make the suite slow.
Scene small(const std::string& name, int width, int height, int samples) {
  const auto s = load_course_scene(name);
  if (!s) return Scene{};
  Scene scene = *s;
  scene.width = width;
  scene.height = height;
  scene.samples = samples;
  return scene;
}

RenderOptions options(int threads, int tile = 32, std::uint64_t seed = 0) {
  RenderOptions o;
  o.threads = threads;
  o.tile_size = tile;
  o.seed = seed;
  return o;
}

TEST(Sampler, one_sample_is_the_pixel_centre) {
  const Sampler s(1, 1234);
  for (std::uint32_t x : {0u, 7u, 1919u}) {
    const glm::vec2 p = s.pixel_point(PixelSample{x, 3, 0});
    EXPECT_EQ(p.x, 0.5f);
    EXPECT_EQ(p.y, 0.5f);
  }
}

TEST(Sampler, values_are_in_the_unit_interval_and_deterministic_per_seed) {
  const Sampler a(16, 1), a_again(16, 1), b(16, 2);
  int differ = 0, n = 0;
  for (std::uint32_t y = 0; y < 8; ++y) {
    for (std::uint32_t x = 0; x < 8; ++x) {
      for (std::uint32_t i = 0; i < 64; ++i) {
        const PixelSample id{x, y, i};
        for (std::uint32_t d = 0; d < 6; ++d) {
          const float v = a.get(id, d);
          ASSERT_GE(v, 0.0f) << x << "," << y << " sample " << i << " dim " << d;
          ASSERT_LT(v, 1.0f) << x << "," << y << " sample " << i << " dim " << d;
          ASSERT_EQ(v, a_again.get(id, d)) << "same seed, same number";
          differ += v != b.get(id, d) ? 1 : 0;
          ++n;
        }
      }
    }
  }
  // Another seed moves (nearly) every number; 24-bit values collide rarely.
  EXPECT_GT(differ, n * 99 / 100);
}

TEST(Sampler, a_pixels_points_are_better_spread_than_random_ones) {
  // 16 points in a 4x4 grid of cells: independent uniform points occupy
  // 10.3 cells on average, rotated R2 points 13.9 (both from 5000 simulated
  // pixels); over 256 pixels the mean's spread is ~0.07 cells, so 12.5
  // separates the two by > 20 standard deviations either side.
  const Sampler s(16, 99);
  int occupied = 0;
  for (std::uint32_t x = 0; x < 256; ++x) {
    std::vector<bool> cell(16, false);
    for (std::uint32_t i = 0; i < 16; ++i) {
      const glm::vec2 p = s.pixel_point(PixelSample{x, 5, i});
      cell[static_cast<std::size_t>(static_cast<int>(p.y * 4.0f) * 4 + static_cast<int>(p.x * 4.0f))] = true;
    }
    occupied += static_cast<int>(std::count(cell.begin(), cell.end(), true));
  }
  EXPECT_GT(occupied / 256.0, 12.5);
}

TEST(PassSchedule, grows_by_four_and_ends_at_the_sample_count) {
  EXPECT_EQ(pass_schedule(1), (std::vector<int>{1}));
  EXPECT_EQ(pass_schedule(0), (std::vector<int>{1}));
  EXPECT_EQ(pass_schedule(2), (std::vector<int>{1, 2}));
  EXPECT_EQ(pass_schedule(16), (std::vector<int>{1, 4, 16}));
  EXPECT_EQ(pass_schedule(100), (std::vector<int>{1, 4, 16, 64, 100}));
  const std::vector<int> big = pass_schedule(INT_MAX);
  EXPECT_EQ(big.back(), INT_MAX);
  EXPECT_TRUE(std::is_sorted(big.begin(), big.end()));
  EXPECT_EQ(std::adjacent_find(big.begin(), big.end()), big.end()) << "strictly increasing";
}

TEST(Samples, one_sample_ignores_the_seed) {
  const Scene scene = small("hw2_sample", 96, 72, 1);
  EXPECT_TRUE(same_bits(render(scene, options(2, 32, 0)), render(scene, options(2, 32, 987654321))));
}

TEST(Samples, sixteen_samples_are_identical_for_any_thread_count_and_tile_size) {
  const Scene scene = small("practice2", 160, 90, 16);
  const HdrImage reference = render(scene, options(1));
  EXPECT_TRUE(same_bits(reference, render(scene, options(2))));
  for (const int tile : {1, 7, 100000}) EXPECT_TRUE(same_bits(reference, render(scene, options(2, tile)))) << tile;
  // ...and they are not the one-sample image (the edges are smoothed).
  Scene one = scene;
  one.samples = 1;
  EXPECT_FALSE(same_bits(reference, render(one, options(2))));
}

TEST(Samples, the_seed_moves_the_samples) {
  const Scene scene = small("practice2", 80, 45, 4);
  EXPECT_TRUE(same_bits(render(scene, options(2, 32, 5)), render(scene, options(1, 9, 5))));
  EXPECT_FALSE(same_bits(render(scene, options(2, 32, 5)), render(scene, options(2, 32, 6))));
}

TEST(Samples, progressive_passes_give_the_single_pass_image_bit_for_bit) {
  const Scene scene = small("hw2_sample", 120, 90, 21);  // passes 1, 4, 16, 21
  const HdrImage single = render(scene, options(2));
  std::vector<PassInfo> seen;
  HdrImage last_mean;
  const HdrImage progressive = render(scene, options(2, 13), {.on_pass = [&](const PassInfo& p, const HdrImage& mean) {
                                        seen.push_back(p);
                                        last_mean = mean;
                                      }});
  EXPECT_TRUE(same_bits(single, progressive));
  EXPECT_TRUE(same_bits(single, last_mean)) << "the last pass's mean is the image";
  ASSERT_EQ(seen.size(), 4u);
  const int done[] = {1, 4, 16, 21};
  for (std::size_t i = 0; i < seen.size(); ++i) {
    EXPECT_EQ(seen[i].pass, static_cast<int>(i) + 1);
    EXPECT_EQ(seen[i].passes, 4);
    EXPECT_EQ(seen[i].samples_done, done[i]);
    EXPECT_EQ(seen[i].samples_total, 21);
  }
}

TEST(Samples, a_pass_mean_is_the_render_with_that_many_samples) {
  // Samples are keyed by their index, not by the total: the mean after the
  // 4-sample pass of a 16-sample render is the 4-sample render.
  const Scene scene = small("practice2", 64, 36, 16);
  HdrImage after4;
  (void)render(scene, options(2), {.on_pass = [&](const PassInfo& p, const HdrImage& mean) {
    if (p.samples_done == 4) after4 = mean;
  }});
  Scene four = scene;
  four.samples = 4;
  EXPECT_TRUE(same_bits(after4, render(four, options(1))));
}

TEST(Samples, render_rect_ranges_summed_in_order_equal_one_range) {
  const Scene scene = small("scene-003", 40, 30, 16);
  const World world(scene);
  const RenderOptions o = options(1);
  const PixelRect rect{3, 4, 27, 21};
  const std::size_t stride = static_cast<std::size_t>(rect.x1 - rect.x0) * 3;
  const std::size_t size = stride * static_cast<std::size_t>(rect.y1 - rect.y0);
  std::vector<float> once(size, -1.0f), parts(size, -1.0f);  // -1: first == 0 must overwrite
  (void)render_rect(world, o, rect, SampleRange{0, 16}, once.data(), stride);
  (void)render_rect(world, o, rect, SampleRange{0, 5}, parts.data(), stride);
  (void)render_rect(world, o, rect, SampleRange{5, 1}, parts.data(), stride);
  (void)render_rect(world, o, rect, SampleRange{6, 10}, parts.data(), stride);
  EXPECT_EQ(std::memcmp(once.data(), parts.data(), size * sizeof(float)), 0);
}

TEST(Samples, progress_counts_tile_samples_up_to_the_total) {
  const Scene scene = small("practice1", 100, 60, 16);
  std::mutex m;
  int last_done = 0, total = 0, calls = 0;
  (void)render(
      scene, options(2, 32),
      {.progress =
           [&](int done, int all, std::uint64_t) {
             const std::lock_guard<std::mutex> lock(m);
             last_done = std::max(last_done, done);
             total = all;
             ++calls;
           },
       .on_pass = [](const PassInfo&, const HdrImage&) {}});
  const int tiles = 4 * 2;  // 100x60 in 32-pixel tiles
  EXPECT_EQ(total, tiles * 16);
  EXPECT_EQ(last_done, total);
  EXPECT_EQ(calls, tiles * 3) << "one call per tile per pass (passes 1, 4, 16)";
}

// Mean absolute difference per channel, over the pixels.
double mean_abs_diff(const HdrImage& a, const HdrImage& b) {
  double s = 0.0;
  for (std::size_t i = 0; i < a.rgb.size(); ++i) s += std::abs(static_cast<double>(a.rgb[i]) - b.rgb[i]);
  return s / static_cast<double>(a.rgb.size());
}

// Anti-aliasing converges: the flat integrator makes every pixel value a
// mix of object colours, so all the error is at edges. The reference is a
// 64-sample render with another seed (independent sample points). Measured
// (160x120 practice1): 0.00332, 0.00146, 0.00069 for 1, 4, 16 samples, a
// factor ~0.45 per step, so the reference's own error is ~0.45 of the
// 16-sample one and inflates that difference by at most ~10 %
// (sqrt(1 + 0.45^2)); the required shrink to 2/3 per step leaves that room.
TEST(Samples, anti_aliased_edges_converge_to_a_supersampled_render) {
  Scene scene = small("practice1", 160, 120, 64);
  scene.integrator = Integrator::flat;
  const HdrImage reference = render(scene, options(2, 32, 777));
  double previous = 0.0;
  for (const int n : {1, 4, 16}) {
    scene.samples = n;
    const double d = mean_abs_diff(render(scene, options(2, 32, 1)), reference);
    if (n > 1) {
      EXPECT_LT(d, previous * 2.0 / 3.0) << n << " samples: " << d << " vs " << previous;
    }
    std::printf("[ info ] %d samples: mean |difference| to 64 samples %.6f\n", n, d);
    previous = d;
  }
}

}  // namespace
}  // namespace rt::test
