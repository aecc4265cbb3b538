// Furnace tests of the path integrator (issue 13): scenes whose radiance is
// known in closed form. Cosine-only sampling of a convex diffuse object in a
// uniform light is exact (brdf cos / pdf = the albedo, every path the same),
// so it is checked to float precision; with light sampling (MIS) each sample
// is random and the mean of N samples is checked against the known value
// within 5 standard errors, the standard error estimated from the same
// samples (a false failure ~ 6e-7 per channel if the estimate is right).

#include <cmath>
#include <numbers>
#include <string>

#include <gtest/gtest.h>

#include "core/sampling/cosine_sampling.h"
#include "core/sampling/unit_circle.h"
#include "tests/core/support/path_test_support.h"

namespace rt::test {
namespace {

constexpr glm::vec3 kAlbedo{0.5f, 0.25f, 0.75f};

Scene camera_scene() {
  Scene s;
  s.width = 32;
  s.height = 32;
  s.camera.position = glm::vec3(0.0f, 0.0f, 5.0f);
  s.camera.fov_x = 0.4f;  // the unit sphere at distance 5 covers the middle of the image
  s.integrator = Integrator::path;
  s.ray_depth = 8;
  return s;
}

Object sphere(const glm::vec3& albedo, const glm::vec3& emission) {
  Object o;
  o.shape = ShapeType::ellipsoid;
  o.size = glm::vec3(1.0f);
  o.color = albedo;
  o.emission = emission;
  return o;
}

// The mean radiance of the image's central 4x4 pixels (all on the sphere),
// `samples` each.
MeanEstimate centre_estimate(const Scene& s, bool mis, int samples) {
  const World world(s);
  RenderOptions o;
  o.seed = 7;
  PathIntegrator path(world, o);
  path.set_light_sampling(mis);
  Moments m;
  for (int y = 14; y < 18; ++y) {
    for (int x = 14; x < 18; ++x) trace_pixel(path, s, o.seed, x, y, samples, [&](const glm::vec3& v) { m.add(v); });
  }
  return m.estimate();
}

void expect_exact(const MeanEstimate& e, const glm::vec3& want) {
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(e.mean[c], want[c], 1e-5) << "channel " << c;
    EXPECT_LT(e.var_of_mean[c], 1e-12) << "channel " << c << ": cosine sampling of a furnace has no noise";
  }
}

void expect_within_noise(const MeanEstimate& e, const glm::vec3& want) {
  for (int c = 0; c < 3; ++c) {
    const double se = std::sqrt(e.var_of_mean[c]);
    EXPECT_GT(se, 0.0) << "channel " << c << ": light sampling should be random here";
    EXPECT_NEAR(e.mean[c], want[c], 5.0 * se + 1e-6) << "channel " << c << ", standard error " << se;
  }
}

// A diffuse, emitting unit sphere under a white sky: L = E + albedo * 1
// (no direction leaving a convex surface comes back to it). With MIS the
// sphere is also the only light, and sampling it from its own surface
// always gives a direction below the surface: half the samples count 0 and
// the other half 2 albedo, so a wrong mixture weight shows as a bias.
TEST(PathFurnace, sphere_under_white_sky) {
  Scene s = camera_scene();
  s.background = glm::vec3(1.0f);
  const glm::vec3 emission(0.1f, 0.2f, 0.3f);
  s.objects.push_back(sphere(kAlbedo, emission));
  expect_exact(centre_estimate(s, false, 64), emission + kAlbedo);
  expect_within_noise(centre_estimate(s, true, 1024), emission + kAlbedo);
}

// The white sky made of an emitting, non-reflecting enclosure that light
// sampling must find: every bounce from the sphere sees radiance 1, so the
// sphere's pixels are the albedo. The enclosures are not spheres, so a wrong
// area density or a missing cosine at the light shows up as a bias.
class PathEnclosure : public ::testing::TestWithParam<ShapeType> {};

TEST_P(PathEnclosure, sphere_inside_an_emitting_shell) {
  Scene s = camera_scene();
  Object shell;
  shell.shape = GetParam();
  shell.size = GetParam() == ShapeType::box ? glm::vec3(9.0f, 7.0f, 11.0f) : glm::vec3(10.0f, 8.0f, 12.0f);
  shell.rotation = glm::normalize(glm::quat(0.9f, 0.1f, 0.3f, -0.2f));
  shell.position = glm::vec3(0.5f, -0.25f, 0.0f);
  shell.color = glm::vec3(0.0f);
  shell.emission = glm::vec3(1.0f);
  s.objects.push_back(shell);
  s.objects.push_back(sphere(kAlbedo, glm::vec3(0.0f)));
  expect_exact(centre_estimate(s, false, 64), kAlbedo);
  expect_within_noise(centre_estimate(s, true, 1024), kAlbedo);
}

INSTANTIATE_TEST_SUITE_P(Shapes, PathEnclosure, ::testing::Values(ShapeType::ellipsoid, ShapeType::box),
                         [](const ::testing::TestParamInfo<ShapeType>& p) {
                           return std::string(p.param == ShapeType::box ? "box" : "ellipsoid");
                         });

// RAY_DEPTH 1: the camera ray alone, so a sphere pixel is its emission only
// (the bounce would be past the limit, which is black).
TEST(PathFurnace, depth_one_is_emission_only) {
  Scene s = camera_scene();
  s.background = glm::vec3(1.0f);
  s.ray_depth = 1;
  s.objects.push_back(sphere(kAlbedo, glm::vec3(0.25f)));
  expect_exact(centre_estimate(s, true, 16), glm::vec3(0.25f));
}

// The polynomial angle of core/sampling/unit_circle.h against libm's, over the whole
// turn: within 1e-6 (its truncation error is 3.2e-7, the rest is float
// rounding), and exactly on the unit circle to float precision.
TEST(PathSampling, unit_circle_matches_libm) {
  for (int i = 0; i < (1 << 16); ++i) {
    const float u = static_cast<float>(i) / 65536.0f;
    const glm::vec2 p = unit_circle(u);
    const double phi = 2.0 * std::numbers::pi * static_cast<double>(u);
    ASSERT_NEAR(p.x, std::cos(phi), 1e-6) << u;
    ASSERT_NEAR(p.y, std::sin(phi), 1e-6) << u;
  }
  const glm::vec2 last = unit_circle(std::nextafter(1.0f, 0.0f));
  EXPECT_NEAR(last.x, 1.0, 1e-6);
  EXPECT_NEAR(last.y, 0.0, 1e-6);
}

// Cosine-weighted directions about a normal: on its side, unit, and with
// the moments of the cosine density (E[cos] = 2/3, E[cos^2] = 1/2).
TEST(PathSampling, cosine_directions_have_the_cosine_moments) {
  const glm::vec3 n = glm::normalize(glm::vec3(0.3f, -0.8f, 0.5f));
  double m1 = 0.0, m2 = 0.0;
  constexpr int kN = 1 << 18;
  for (int i = 0; i < kN; ++i) {
    CounterRng rng(3, 0, 0, static_cast<std::uint32_t>(i));
    const float u1 = rng.uniform();
    const glm::vec3 d = cosine_direction(n, u1, rng.uniform());
    ASSERT_NEAR(glm::length(d), 1.0f, 1e-5f);
    const double c = glm::dot(d, n);
    ASSERT_GE(c, -1e-6);
    m1 += c;
    m2 += c * c;
  }
  // Standard errors: sqrt(Var cos / N) = sqrt((1/2 - 4/9) / 2^18) = 4.6e-4,
  // and sqrt((E cos^4 - 1/4) / N) = sqrt((1/3 - 1/4) / 2^18) = 5.6e-4; 5 of each.
  EXPECT_NEAR(m1 / kN, 2.0 / 3.0, 2.3e-3);
  EXPECT_NEAR(m2 / kN, 0.5, 2.8e-3);
}

}  // namespace
}  // namespace rt::test
