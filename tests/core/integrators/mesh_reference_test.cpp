// The course's homework-5 reference (issue 11; the suite name matches the
// TSan preset's PathReference exclusion, as the homework-3 ones): practice5_1 (a TRIANGLE
// standing on a plane under a white sky, path traced) against the lecturer's
// official PNG, judged as the homework-3 references are (path_reference_test):
// the mean absolute difference of 8x8 block means and the mean signed
// difference per channel, 0..255 units. The scene asks for 512 samples; the
// test renders kSamples (a block mean then averages 64 x kSamples samples)
// and the bounds are derived from the noise as the comment at kBlockMad says.
// On failure actual.png, expected.png and diff.png go to the artifacts directory.

#include <cmath>
#include <cstdio>
#include <string>

#include <gtest/gtest.h>

#include "core/metrics/image_compare.h"
#include "core/image/image_io.h"
#include "tests/core/support/mesh_test_support.h"
#include "tests/core/support/path_test_support.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

constexpr int kSamples = 16;

TEST(MeshPathReference, practice5_1_matches_the_official_render) {
  auto scene = load_course_scene("practice5_1");
  ASSERT_TRUE(scene);
  ASSERT_EQ(scene->integrator, Integrator::path);
  int triangles = 0;
  for (const Object& o : scene->objects) triangles += o.shape == ShapeType::triangle ? 1 : 0;
  ASSERT_EQ(triangles, 1);
  const auto png = read_file(course_dir() / "practice5_1.png");
  ASSERT_TRUE(png);
  const DecodeResult expected = decode_image(*png, std::int64_t{1} << 24);
  ASSERT_TRUE(expected.image) << expected.error;
  const Image8 actual = to_8bit(render_path(*scene, 0, kSamples), scene->integrator);
  ASSERT_EQ(actual.width, expected.image->width);
  ASSERT_EQ(actual.height, expected.image->height);
  const BlockCompare r = block_compare(actual, *expected.image);
  std::printf("practice5_1 at %d samples: block-MAD %.3f, bias %+.3f %+.3f %+.3f\n", kSamples, r.block_mad,
              r.bias[0], r.bias[1], r.bias[2]);
  // Bounds from the noise: a block mean averages 64 x 16 = 1024 samples, and
  // this scene (a sky and two diffuse surfaces) is quiet: seeds 0 and 7 gave
  // block-MAD 0.178 / 0.18 and |bias| <= 0.1 (noise, the reference's own
  // noise and any real difference together). Three times that: a wrong
  // triangle (placement, normal, inside side) moves far more (the scene
  // without it: 4.5).
  constexpr double kBlockMad = 0.6, kBias = 0.3;
  bool ok = r.block_mad <= kBlockMad;
  EXPECT_LE(r.block_mad, kBlockMad);
  for (int c = 0; c < 3; ++c) {
    EXPECT_LE(std::fabs(r.bias[c]), kBias) << "channel " << c;
    ok = ok && std::fabs(r.bias[c]) <= kBias;
  }
  // Not vacuous: without its triangle the scene is far from the reference.
  Scene bare = *scene;
  std::erase_if(bare.objects, [](const Object& o) { return o.shape == ShapeType::triangle; });
  const BlockCompare without = block_compare(to_8bit(render_path(bare, 0, 4), bare.integrator), *expected.image);
  std::printf("without its triangle at 4 samples: block-MAD %.3f\n", without.block_mad);
  EXPECT_GT(without.block_mad, 5.0 * kBlockMad);
  if (!ok) {
    const auto dir = artifact_dir();
    write_file(dir / "actual.png", encode_png(actual));
    write_file(dir / "expected.png", encode_png(*expected.image));
    write_file(dir / "diff.png", encode_png(diff_image(actual, *expected.image, 8)));
  }
}

}  // namespace
}  // namespace rt::test
