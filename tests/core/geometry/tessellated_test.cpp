// Issue 11's bar for meshes against the analytic shapes: practice2 with its
// ellipsoids replaced by icospheres of 20,480 triangles each (smooth
// normals: the sphere's own) renders within MAD 0.6 (0..255) of the
// analytic practice2, with at most 1.5 % of pixels off by more than 8 in
// any channel. At a quarter of its size (480x270) to stay cheap. On
// failure both images go to the test's artifact directory.

#include <cmath>
#include <cstdlib>
#include <memory>

#include <gtest/gtest.h>

#include "core/image/image_io.h"
#include "tests/core/support/mesh_support.h"
#include "tests/core/support/test_support.h"

namespace rt {
namespace {

TEST(Tessellated, practice2_with_meshed_spheres_matches_the_analytic_one) {
  std::optional<Scene> analytic = test::load_course_scene("practice2");
  ASSERT_TRUE(analytic);
  analytic->width = 480;
  analytic->height = 270;
  Scene meshed = *analytic;
  Mesh sphere = test::icosphere(5);
  ASSERT_GE(sphere.triangle_count(), 15000u);
  sphere.normals = sphere.positions;  // the unit sphere's normals
  meshed.meshes.push_back(std::make_shared<const Mesh>(sphere));
  int replaced = 0;
  for (Object& o : meshed.objects) {
    if (o.shape != ShapeType::ellipsoid) continue;
    o.shape = ShapeType::mesh;
    o.mesh = 0;
    o.linear = glm::mat3(glm::vec3(o.size.x, 0, 0), glm::vec3(0, o.size.y, 0), glm::vec3(0, 0, o.size.z));
    ++replaced;
  }
  ASSERT_GE(replaced, 3);
  const Image8 a = test::render_8bit(*analytic), m = test::render_8bit(meshed);
  ASSERT_EQ(a.rgb.size(), m.rgb.size());
  double sum = 0.0;
  std::size_t off = 0;
  for (std::size_t p = 0; p < a.rgb.size(); p += 3) {
    int worst = 0;
    for (int c = 0; c < 3; ++c) {
      const int d = std::abs(int{a.rgb[p + static_cast<std::size_t>(c)]} - int{m.rgb[p + static_cast<std::size_t>(c)]});
      sum += d;
      worst = std::max(worst, d);
    }
    if (worst > 8) ++off;
  }
  const double mad = sum / static_cast<double>(a.rgb.size());
  const double off_share = static_cast<double>(off) / static_cast<double>(a.rgb.size() / 3);
  EXPECT_LE(mad, 0.6);
  EXPECT_LE(off_share, 0.015);
  if (HasFailure()) {
    test::write_file(test::artifact_dir() / "expected.png", encode_png(a));
    test::write_file(test::artifact_dir() / "actual.png", encode_png(m));
  }
  std::printf("practice2 meshed: MAD %.4f, %.3f %% of pixels off by more than 8\n", mad, 100.0 * off_share);
}

}  // namespace
}  // namespace rt
