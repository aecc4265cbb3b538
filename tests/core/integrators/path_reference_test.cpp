// The course's path-traced references (issue 13): practice3_1..3 rendered at
// their own SAMPLES (64) against the lecturer's ~4k-sample PNGs, judged as
// the issue says: the mean absolute difference of 8x8 block means <= 2.5 and
// the mean signed difference of every channel within +-1.5 (0..255 units).
// A block mean averages 64 pixels, so 64-sample noise (~5 units a pixel in
// the darker corners) shrinks to ~0.6; tone mapping a noisy mean darkens it
// (ACES and gamma are concave), which is what the bias bound limits.
// At 1024 samples (opt-in: RT_PATH_1024=1, ~16x the time) the bounds are
// 1.0 and 0.5. Figures are printed either way; on failure actual.png,
// expected.png and diff.png go to the artifacts directory.

#include <cstdlib>
#include <string>

#include <gtest/gtest.h>

#include "core/metrics/image_compare.h"
#include "core/image/image_io.h"
#include "tests/core/support/path_test_support.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

struct Bounds {
  int samples;  // 0: the scene's own
  double block_mad;
  double bias;
};

void check_reference(const std::string& name, const Bounds& b) {
  auto scene = load_course_scene(name);
  ASSERT_TRUE(scene);
  ASSERT_EQ(scene->integrator, Integrator::path);
  if (b.samples > 0) scene->samples = b.samples;
  const auto png = read_file(course_dir() / (name + ".png"));
  ASSERT_TRUE(png);
  const DecodeResult expected = decode_image(*png, std::int64_t{1} << 24);
  ASSERT_TRUE(expected.image) << expected.error;
  const Image8 actual = to_8bit(render_path(*scene, 0, scene->samples), scene->integrator);
  ASSERT_EQ(actual.width, expected.image->width);
  ASSERT_EQ(actual.height, expected.image->height);
  const BlockCompare r = block_compare(actual, *expected.image);
  std::printf("%s at %d samples: block-MAD %.3f, bias %+.3f %+.3f %+.3f\n", name.c_str(), scene->samples,
              r.block_mad, r.bias[0], r.bias[1], r.bias[2]);
  bool ok = r.block_mad <= b.block_mad;
  EXPECT_LE(r.block_mad, b.block_mad) << name;
  for (int c = 0; c < 3; ++c) {
    EXPECT_LE(std::fabs(r.bias[c]), b.bias) << name << " channel " << c;
    ok = ok && std::fabs(r.bias[c]) <= b.bias;
  }
  if (!ok) {
    const auto dir = artifact_dir();
    write_file(dir / "actual.png", encode_png(actual));
    write_file(dir / "expected.png", encode_png(*expected.image));
    write_file(dir / "diff.png", encode_png(diff_image(actual, *expected.image, 8)));
  }
}

class PathReference : public ::testing::TestWithParam<std::string> {};

TEST_P(PathReference, own_samples) { check_reference(GetParam(), {0, 2.5, 1.5}); }

TEST_P(PathReference, samples_1024) {
  const char* on = std::getenv("RT_PATH_1024");
  if (on == nullptr || std::string(on) != "1") GTEST_SKIP() << "opt-in: RT_PATH_1024=1";
  check_reference(GetParam(), {1024, 1.0, 0.5});
}

INSTANTIATE_TEST_SUITE_P(Course, PathReference, ::testing::Values("practice3_1", "practice3_2", "practice3_3"));

}  // namespace
}  // namespace rt::test
