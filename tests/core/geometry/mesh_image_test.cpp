// Image tests of triangles and meshes (issue 11, "Done when"):
//  - practice2 with its three spheres replaced by tessellated ones (15,552
//    triangles each, smooth normals) renders within MAD 0.6 (0..255) and
//    <= 1.5 % of pixels off by more than 8 of the analytic practice2;
//  - random scenes mixing TRIANGLE objects, meshes (shared, placed by
//    non-uniform linear maps, flat and smooth) and the analytic shapes agree
//    with the independent double-precision renderer of reference_whitted.h
//    pixel for pixel except at edges.
// On failure actual.png, expected.png and diff.png go to the artifacts directory.

#include <algorithm>
#include <cstdint>
#include <cstdio>
#include <random>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

#include <gtest/gtest.h>

#include "core/render/camera_rays.h"
#include "core/metrics/image_compare.h"
#include "core/image/image_io.h"
#include "core/accel/world.h"
#include "tests/core/support/mesh_test_support.h"
#include "tests/core/support/reference_whitted.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

void write_artifacts(const Image8& actual, const Image8& expected) {
  const auto dir = artifact_dir();
  write_file(dir / "actual.png", encode_png(actual));
  write_file(dir / "expected.png", encode_png(expected));
  write_file(dir / "diff.png", encode_png(diff_image(actual, expected, 8)));
  std::printf("images in %s\n", dir.string().c_str());
}

// practice2 at half its size (960x540: a quarter of the golden test's
// pixels; the full-size figures are in the report) with and without its
// spheres tessellated. At n = 36 a sphere is 15,552 triangles whose vertices
// lie on it: the flat facets' chord error is under 0.1 pixel at this size,
// and the smooth normals make the shading the sphere's, so what differs is
// the silhouettes' and the glass sphere's refraction edges.
TEST(MeshImages, practice2_with_tessellated_spheres_matches_the_analytic_one) {
  auto scene = load_course_scene("practice2");
  ASSERT_TRUE(scene);
  scene->width = 960;
  scene->height = 540;
  int spheres = 0;
  for (const Object& o : scene->objects) spheres += o.shape == ShapeType::ellipsoid ? 1 : 0;
  ASSERT_EQ(spheres, 3);
  const Scene meshed = tessellate_ellipsoids(*scene, 36, true);
  ASSERT_GE(meshed.meshes.back()->triangle_count(), 15'000u);
  for (const Object& o : meshed.objects) ASSERT_NE(o.shape, ShapeType::ellipsoid);

  const Image8 analytic = render_8bit(*scene, 2);
  const Image8 actual = render_8bit(meshed, 2);
  const CompareResult r = compare_images(actual, analytic, 8);
  std::printf("tessellated practice2 %dx%d: MAD %.4f, %.4f%% of pixels over 8\n", scene->width, scene->height,
              r.mean_abs_diff, 100.0 * r.share_over());
  RecordProperty("mean_abs_diff", std::to_string(r.mean_abs_diff));
  RecordProperty("share_over", std::to_string(r.share_over()));
  EXPECT_LE(r.mean_abs_diff, 0.6);
  EXPECT_LE(r.share_over(), 0.015);
  // Not vacuous: the meshes are really there (a render without the spheres
  // is far off).
  Scene none = *scene;
  none.objects.erase(std::remove_if(none.objects.begin(), none.objects.end(),
                                    [](const Object& o) { return o.shape == ShapeType::ellipsoid; }),
                     none.objects.end());
  EXPECT_GT(compare_images(render_8bit(none, 2), analytic, 8).share_over(), 0.1);
  if (r.mean_abs_diff > 0.6 || r.share_over() > 0.015) write_artifacts(actual, analytic);
}

class Random {
 public:
  explicit Random(std::uint32_t seed) : gen_(seed) {}
  float uniform(float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(gen_); }
  int below(int n) { return static_cast<int>(std::uniform_int_distribution<int>(0, n - 1)(gen_)); }
  glm::vec3 in_box(glm::vec3 lo, glm::vec3 hi) {
    return {uniform(lo.x, hi.x), uniform(lo.y, hi.y), uniform(lo.z, hi.z)};
  }
  glm::quat rotation() {
    std::normal_distribution<float> n;
    return glm::normalize(glm::quat(n(gen_), n(gen_), n(gen_), n(gen_)));
  }
  glm::vec3 color() { return in_box(glm::vec3(0.15f), glm::vec3(1.0f)); }
  // Diffuse mostly; mirrors and glass often enough to send rays around.
  void material(Object& o) {
    const float m = uniform(0.0f, 1.0f);
    o.material = m < 0.6f ? Material::diffuse : m < 0.8f ? Material::metallic : Material::dielectric;
    o.ior = uniform(1.2f, 1.8f);
  }

 private:
  std::mt19937 gen_;
};

// A triangle of reasonable shape (area and smallest height not tiny).
std::array<glm::vec3, 3> random_triangle(Random& rnd) {
  for (;;) {
    std::array<glm::vec3, 3> v{};
    for (glm::vec3& p : v) p = rnd.in_box(glm::vec3(-1.6f), glm::vec3(1.6f));
    const float area2 = glm::length(glm::cross(v[1] - v[0], v[2] - v[0]));
    float longest = 0.0f;
    for (int k = 0; k < 3; ++k) longest = std::max(longest, glm::length(v[(k + 1) % 3] - v[k]));
    if (area2 > 1.0f && area2 / (longest * longest) > 0.25f) return v;
  }
}

// 128x96, a ground plane, three ellipsoids or boxes, four to six TRIANGLE
// objects (sometimes a run sharing one placement and material: the core may
// merge those into one mesh), a flat cube-sphere placed twice by non-uniform
// linear maps and a smooth one placed uniformly scaled (normals transform
// by the inverse transpose, which for those is the same up to scale
// whichever order the core normalises in); a directional and a point light.
Scene random_mixed_scene(std::uint32_t seed) {
  Random rnd(seed);
  Scene s;
  s.width = 128;
  s.height = 96;
  s.integrator = Integrator::whitted;
  s.ray_depth = 4 + rnd.below(3);
  s.background = rnd.in_box(glm::vec3(0.1f), glm::vec3(0.7f));
  s.ambient = glm::vec3(rnd.uniform(0.03f, 0.15f));
  const glm::vec3 from = rnd.in_box({-1.0f, 2.0f, 7.5f}, {1.0f, 3.0f, 8.5f});
  s.camera.position = from;
  s.camera.forward = glm::normalize(glm::vec3(0.0f, 1.0f, -0.5f) - from);
  s.camera.right = glm::normalize(glm::cross(s.camera.forward, glm::vec3(0.0f, 1.0f, 0.0f)));
  s.camera.up = glm::cross(s.camera.right, s.camera.forward);
  s.camera.fov_x = rnd.uniform(0.9f, 1.2f);
  Light sun;
  sun.type = LightType::directional;
  sun.direction = rnd.in_box({-0.6f, 0.5f, -0.6f}, {0.6f, 1.0f, 0.6f});
  sun.intensity = glm::vec3(rnd.uniform(0.5f, 1.2f));
  Light lamp;
  lamp.type = LightType::point;
  lamp.position = rnd.in_box({-3.0f, 3.5f, -1.0f}, {3.0f, 5.0f, 3.0f});
  lamp.intensity = rnd.color() * 2.0f;
  lamp.attenuation = {1.0f, 0.0f, 0.05f};
  s.lights = {sun, lamp};

  const glm::vec3 lo{-3.5f, 0.4f, -3.0f}, hi{3.5f, 2.8f, 2.0f};
  Object ground;
  ground.shape = ShapeType::plane;
  ground.size = {0.0f, 1.0f, 0.0f};
  ground.color = rnd.color();
  s.objects.push_back(ground);
  for (int i = 0; i < 3; ++i) {
    Object o;
    o.shape = rnd.below(2) == 0 ? ShapeType::ellipsoid : ShapeType::box;
    o.size = rnd.in_box(glm::vec3(0.3f), glm::vec3(0.8f));
    o.position = rnd.in_box(lo, hi);
    o.rotation = rnd.rotation();
    o.color = rnd.color();
    rnd.material(o);
    s.objects.push_back(o);
  }
  const int triangles = 4 + rnd.below(3);
  for (int i = 0; i < triangles;) {
    Object o;
    o.shape = ShapeType::triangle;
    o.position = rnd.in_box(lo, hi);
    o.rotation = rnd.rotation();
    o.color = rnd.color();
    rnd.material(o);
    const int run = rnd.below(2) == 0 ? 1 : 2 + rnd.below(2);
    for (int k = 0; k < run && i < triangles; ++k, ++i) {
      o.vertices = random_triangle(rnd);
      s.objects.push_back(o);
    }
  }
  s.meshes.push_back(unit_sphere_mesh(2, false));  // 48 triangles
  s.meshes.push_back(unit_sphere_mesh(2, true));   // the same, smooth
  for (int i = 0; i < 2; ++i) {
    Object o;
    o.shape = ShapeType::mesh;
    o.mesh = 0;
    o.position = rnd.in_box(lo, hi);
    o.rotation = rnd.rotation();
    // A shear and a non-uniform scale; det > 0, so the winding stays outward.
    glm::mat3 linear(1.0f);
    for (int k = 0; k < 3; ++k) linear[k][k] = rnd.uniform(0.6f, 1.4f);
    linear[1][0] = rnd.uniform(-0.3f, 0.3f);
    o.linear = linear;
    o.color = rnd.color();
    rnd.material(o);
    s.objects.push_back(o);
  }
  Object smooth;
  smooth.shape = ShapeType::mesh;
  smooth.mesh = 1;
  smooth.position = rnd.in_box(lo, hi);
  smooth.rotation = rnd.rotation();
  smooth.linear = glm::mat3(rnd.uniform(0.7f, 1.2f));
  smooth.color = rnd.color();
  rnd.material(smooth);
  s.objects.push_back(smooth);
  return s;
}

struct Agreement {
  int pixels = 0;
  int edges = 0;
  int colour_off = 0;       // non-edge pixels with a channel off by more than 1
  int hit_off = 0;          // non-edge pixels whose camera ray hit another (object, primitive)
  int triangle_pixels = 0;  // non-edge pixels whose camera ray hit a triangle or mesh
  std::string first;        // the first disagreement, described
};

// The core's render of `scene` against the reference render of `reference`
// (the same scene, unless a test perturbs it). A pixel is an edge when one
// of its 8 neighbours has another hit signature in the reference render;
// every other pixel must agree within 1 unit in each channel (float against
// double arithmetic moves a tone-mapped value across a rounding boundary now
// and then, never further) and its camera ray must hit the same (object,
// primitive) in the core's World.
Agreement agree(const Scene& scene, const Scene& reference, Image8* actual_out, Image8* expected_out) {
  const ReferenceWhitted ref(reference);
  const int w = scene.width, h = scene.height;
  std::vector<ReferenceWhitted::Pixel> px(static_cast<std::size_t>(w) * h);
  HdrImage ref_hdr{w, h, FloatBuffer(static_cast<std::size_t>(w) * h * 3)};
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      px[i] = ref.pixel(x, y);
      for (int c = 0; c < 3; ++c) ref_hdr.rgb[3 * i + c] = static_cast<float>(px[i].radiance[c]);
    }
  }
  const Image8 expected = to_8bit(ref_hdr, Integrator::whitted);
  const Image8 actual = render_8bit(scene, 2);
  const World world(scene);
  const CameraRays camera(scene);
  Agreement a;
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const std::size_t i = static_cast<std::size_t>(y) * w + x;
      ++a.pixels;
      bool edge = false;
      for (int dy = -1; dy <= 1 && !edge; ++dy) {
        for (int dx = -1; dx <= 1; ++dx) {
          const int nx = x + dx, ny = y + dy;
          if (nx < 0 || ny < 0 || nx >= w || ny >= h) continue;
          if (px[static_cast<std::size_t>(ny) * w + nx].signature != px[i].signature) {
            edge = true;
            break;
          }
        }
      }
      if (edge) {
        ++a.edges;
        continue;
      }
      int off = 0;
      for (int c = 0; c < 3; ++c) off = std::max(off, std::abs(actual.rgb[3 * i + c] - expected.rgb[3 * i + c]));
      const std::optional<Hit> hit = world.intersect(camera.at(x, y));
      const std::uint32_t object = hit ? hit->object : ReferenceWhitted::kNone;
      const std::uint32_t primitive = hit ? hit->primitive : 0;
      const bool hit_same = object == px[i].object && primitive == px[i].primitive;
      if (px[i].object != ReferenceWhitted::kNone) {
        const ShapeType shape = scene.objects[px[i].object].shape;
        if (shape == ShapeType::triangle || shape == ShapeType::mesh) ++a.triangle_pixels;
      }
      if (off > 1) ++a.colour_off;
      if (!hit_same) ++a.hit_off;
      if ((off > 1 || !hit_same) && a.first.empty()) {
        a.first = "pixel (" + std::to_string(x) + ", " + std::to_string(y) + "): channel off by " +
                  std::to_string(off) + "; camera ray hits (" + std::to_string(object) + ", " +
                  std::to_string(primitive) + "), reference (" + std::to_string(px[i].object) + ", " +
                  std::to_string(px[i].primitive) + ")";
      }
    }
  }
  if (actual_out != nullptr) *actual_out = actual;
  if (expected_out != nullptr) *expected_out = expected;
  return a;
}

TEST(MeshImages, random_mixed_scenes_agree_with_the_independent_renderer_except_at_edges) {
  constexpr int kScenes = 12;
  int edges = 0, pixels = 0, triangle_pixels = 0;
  for (std::uint32_t seed = 1; seed <= kScenes; ++seed) {
    const Scene scene = random_mixed_scene(seed);
    Image8 actual, expected;
    const Agreement a = agree(scene, scene, &actual, &expected);
    edges += a.edges;
    pixels += a.pixels;
    triangle_pixels += a.triangle_pixels;
    EXPECT_EQ(a.colour_off, 0) << "seed " << seed << ": " << a.first;
    EXPECT_EQ(a.hit_off, 0) << "seed " << seed << ": " << a.first;
    if (a.colour_off != 0 || a.hit_off != 0) write_artifacts(actual, expected);
  }
  std::printf("%d scenes: %.1f%% of pixels are edges; %d non-edge pixels see a triangle or mesh first\n", kScenes,
              100.0 * edges / pixels, triangle_pixels);
  // Not vacuous: most pixels are judged, and many of them are triangles'.
  EXPECT_LT(edges, pixels / 2);
  EXPECT_GT(triangle_pixels, pixels / 40);
}

// The comparison itself catches a wrong triangle: the reference renders a
// scene whose TRIANGLE objects are nudged by a tenth of a unit.
TEST(MeshImages, the_comparison_catches_a_moved_triangle) {
  int caught = 0;
  for (std::uint32_t seed = 1; seed <= 4; ++seed) {
    const Scene scene = random_mixed_scene(seed);
    Scene moved = scene;
    for (Object& o : moved.objects) {
      if (o.shape == ShapeType::triangle) o.position.x += 0.1f;
    }
    const Agreement a = agree(scene, moved, nullptr, nullptr);
    caught += a.colour_off + a.hit_off > 0 ? 1 : 0;
  }
  EXPECT_EQ(caught, 4);
}

}  // namespace
}  // namespace rt::test
