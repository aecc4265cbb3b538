// The light seam (core/lights/light_set.h) against independent truth: the
// order of a scene's lights, a punctual light's sample as lecture 2 lights
// it (the bits of sample_light), an area light's sampled directions and
// density (the density of the returned direction equals pdf_li; Monte Carlo
// estimates of a sphere's solid angle and of the density's integral with
// tolerances from their variances), the background's uniform density, and
// the lights' power by formula.

#include <bit>
#include <cmath>
#include <numbers>
#include <random>

#include <glm/geometric.hpp>

#include <gtest/gtest.h>

#include "core/lights/light_set.h"

namespace rt::test {
namespace {

Scene lit_scene() {
  Scene s;
  s.integrator = Integrator::path;
  s.background = glm::vec3(0.2f, 0.3f, 0.4f);
  Light point;
  point.type = LightType::point;
  point.intensity = glm::vec3(2.0f, 3.0f, 4.0f);
  point.position = glm::vec3(1.0f, 5.0f, -2.0f);
  point.attenuation = glm::vec3(1.0f, 0.5f, 0.25f);
  Light sun;
  sun.type = LightType::directional;
  sun.intensity = glm::vec3(1.0f);
  sun.direction = glm::normalize(glm::vec3(0.0f, 1.0f, 1.0f));
  s.lights = {point, sun};
  Object ball;  // an emitting sphere of radius 0.5 at (0, 0, -4)
  ball.shape = ShapeType::ellipsoid;
  ball.size = glm::vec3(0.5f);
  ball.position = glm::vec3(0.0f, 0.0f, -4.0f);
  ball.emission = glm::vec3(5.0f, 6.0f, 7.0f);
  Object tri;  // an emitting triangle of area 2
  tri.shape = ShapeType::triangle;
  tri.vertices = {glm::vec3(0.0f), glm::vec3(2.0f, 0.0f, 0.0f), glm::vec3(0.0f, 2.0f, 0.0f)};
  tri.position = glm::vec3(3.0f, 0.0f, 0.0f);
  tri.emission = glm::vec3(1.0f);
  Object dark;  // not a light
  dark.shape = ShapeType::box;
  s.objects = {ball, tri, dark};
  return s;
}

TEST(LightSet, lights_in_order_punctual_area_background) {
  const Scene s = lit_scene();
  const LightSet set(s, s.lights);
  ASSERT_EQ(set.size(), 5u);
  EXPECT_EQ(set.kind(0), LightKind::point);
  EXPECT_EQ(set.kind(1), LightKind::directional);
  EXPECT_EQ(set.kind(2), LightKind::area);
  EXPECT_EQ(set.kind(3), LightKind::area);
  EXPECT_EQ(set.kind(4), LightKind::background);
  Scene whitted = s;
  whitted.integrator = Integrator::whitted;  // the background is not a light there
  EXPECT_EQ(LightSet(whitted, whitted.lights).size(), 4u);
}

TEST(LightSet, punctual_sample_is_lecture_twos_light_bit_for_bit) {
  const Scene s = lit_scene();
  const LightSet set(s, s.lights);
  std::mt19937 gen(11);
  std::uniform_real_distribution<float> coord(-10.0f, 10.0f);
  for (int k = 0; k < 1000; ++k) {
    Hit hit;
    hit.point = glm::vec3(coord(gen), coord(gen), coord(gen));
    hit.normal = hit.shading = glm::normalize(glm::vec3(coord(gen), coord(gen), coord(gen)));
    for (std::size_t i = 0; i < 2; ++i) {
      const LightSample want = sample_light(s.lights[i], hit);
      const LightLiSample got = set.sample_li(i, hit.point, glm::vec3(0.5f));
      EXPECT_TRUE(got.delta);
      EXPECT_EQ(set.pdf_li(i, hit.point, got.wi), 0.0f);
      const glm::vec3 term = got.li * glm::dot(got.wi, hit.shading);
      for (int a = 0; a < 3; ++a) {
        EXPECT_EQ(std::bit_cast<std::uint32_t>(got.wi[a]), std::bit_cast<std::uint32_t>(want.l[a]));
        EXPECT_EQ(std::bit_cast<std::uint32_t>(term[a]), std::bit_cast<std::uint32_t>(want.term[a]));
      }
      EXPECT_EQ(got.distance, want.t_max);
    }
  }
  // And by formula: I / (c0 + c1 r + c2 r^2) at distance r.
  const glm::vec3 x(1.0f, 1.0f, -2.0f);  // 4 below the point light
  const LightLiSample p = set.sample_li(0, x, glm::vec3(0.0f));
  EXPECT_NEAR(p.distance, 4.0f, 1e-6f);
  EXPECT_NEAR(p.li.x, 2.0f / (1.0f + 2.0f + 4.0f), 1e-6f);
}

// From x, sample_li's directions towards the sphere: each one's density is
// pdf_li, each points at the sphere, and the mean of 1 / pdf is the solid
// angle it subtends, 2 pi (1 - sqrt(1 - (r / d)^2)).
TEST(LightSet, area_light_samples_estimate_the_solid_angle) {
  const Scene s = lit_scene();
  const LightSet set(s, s.lights);
  const glm::vec3 x(0.0f, 0.0f, 0.0f);  // 4 from the sphere's centre
  const double r = 0.5, dist = 4.0;
  const double omega = 2.0 * std::numbers::pi * (1.0 - std::sqrt(1.0 - (r / dist) * (r / dist)));
  std::mt19937 gen(5);
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);
  constexpr int kN = 200000;
  double sum = 0.0, sum2 = 0.0;
  int silhouette = 0;
  for (int k = 0; k < kN; ++k) {
    const LightLiSample smp = set.sample_li(2, x, glm::vec3(u01(gen), u01(gen), u01(gen)));
    ASSERT_FALSE(smp.delta);
    if (!(smp.pdf > 0.0f)) {
      // A point on the silhouette whose direction, rounded, grazes past the
      // sphere: density 0 (the path integrator gives it weight 0). It adds
      // 0 to the estimate, a bias of its share, far below the tolerance.
      ++silhouette;
      continue;
    }
    EXPECT_EQ(smp.li, glm::vec3(5.0f, 6.0f, 7.0f));
    EXPECT_NEAR(smp.pdf, set.pdf_li(2, x, smp.wi), 1e-4f * smp.pdf);
    // Uniform points of the sphere include its far side: those directions
    // point into the same cone, and pdf_li sums both crossings, so it is the
    // density of the direction however it was drawn.
    const double cos_axis = -smp.wi.z;
    ASSERT_GE(cos_axis, std::sqrt(1.0 - (r / dist) * (r / dist)) - 1e-5);
    const double inv = 1.0 / smp.pdf;
    sum += inv;
    sum2 += inv * inv;
  }
  EXPECT_LT(silhouette, kN / 1000);
  const double mean = sum / kN;
  const double sd = std::sqrt((sum2 / kN - mean * mean) / kN);
  // E[1 / p(w)] over w ~ p is the measure of p's support: the cone.
  EXPECT_NEAR(mean, omega, 5.0 * sd + 1e-6) << "sd of the mean " << sd;
}

// The density of an area light integrates to 1 over the sphere: with
// directions uniform on the sphere, E[4 pi pdf_li(w)] = 1.
TEST(LightSet, area_light_density_integrates_to_one) {
  const Scene s = lit_scene();
  const LightSet set(s, s.lights);
  std::mt19937 gen(9);
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);
  for (std::size_t light : {std::size_t{2}, std::size_t{3}}) {
    const glm::vec3 x = light == 2 ? glm::vec3(0.0f, 0.0f, -2.5f) : glm::vec3(3.5f, 0.5f, 1.0f);
    constexpr int kN = 400000;
    double sum = 0.0, sum2 = 0.0;
    for (int k = 0; k < kN; ++k) {
      const float z = 1.0f - 2.0f * u01(gen), phi = 2.0f * std::numbers::pi_v<float> * u01(gen);
      const float rr = std::sqrt(std::fmax(0.0f, 1.0f - z * z));
      const glm::vec3 w(rr * std::cos(phi), rr * std::sin(phi), z);
      const double v = 4.0 * std::numbers::pi * set.pdf_li(light, x, w);
      sum += v;
      sum2 += v * v;
    }
    const double mean = sum / kN;
    const double sd = std::sqrt((sum2 / kN - mean * mean) / kN);
    EXPECT_NEAR(mean, 1.0, 5.0 * sd) << "light " << light << ", sd of the mean " << sd;
  }
}

TEST(LightSet, background_is_uniform_over_the_sphere) {
  const Scene s = lit_scene();
  const LightSet set(s, s.lights);
  const LightLiSample b = set.sample_li(4, glm::vec3(0.0f), glm::vec3(0.3f, 0.7f, 0.0f));
  EXPECT_NEAR(glm::length(b.wi), 1.0f, 1e-6f);
  EXPECT_FLOAT_EQ(b.pdf, 1.0f / (4.0f * std::numbers::pi_v<float>));
  EXPECT_EQ(b.li, s.background);
  EXPECT_TRUE(std::isinf(b.distance));
}

TEST(LightSet, power_by_formula) {
  const Scene s = lit_scene();
  const LightSet set(s, s.lights);
  const float pi = std::numbers::pi_v<float>;
  EXPECT_NEAR(set.power(0).y, 4.0f * pi * 3.0f, 1e-4f);  // point: 4 pi I
  // the triangle: area 2, both sides: 2 pi A Le
  EXPECT_NEAR(set.power(3).x, 2.0f * pi * 2.0f * 1.0f, 1e-4f);
  // the sphere: pi Le 4 pi r^2 (Thomsen's formula is exact for a sphere)
  EXPECT_NEAR(set.power(2).x, pi * 5.0f * 4.0f * pi * 0.25f, 1e-3f);
  // directional and background: through the scene's bounding disc, > 0
  EXPECT_GT(set.power(1).x, 0.0f);
  EXPECT_GT(set.power(4).z, 0.0f);
}

}  // namespace
}  // namespace rt::test
