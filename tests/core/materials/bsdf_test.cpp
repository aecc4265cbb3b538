// The material seam (core/materials/bsdf.h) against independent truth: the
// Lambertian lobe's value and density integrate as they must (numerical
// quadrature over the hemisphere), its sampling matches its density (a
// chi-square test over (cos theta, phi) cells), its weight is f cos / pdf;
// the mirror is reflection; the course's dielectric reflects with Schlick's
// probability (a binomial tolerance), refracts by Snell's law and reflects
// always past the critical angle; make_bsdf maps the scene's materials.

#include <cmath>
#include <numbers>
#include <random>
#include <vector>

#include <glm/geometric.hpp>

#include <gtest/gtest.h>

#include "core/materials/bsdf.h"

namespace rt::test {
namespace {

constexpr float kPi = std::numbers::pi_v<float>;

glm::vec3 spherical(float cos_theta, float phi, const glm::vec3& n) {
  const Basis b = tangent_basis(n);
  const float sin_theta = std::sqrt(std::fmax(0.0f, 1.0f - cos_theta * cos_theta));
  return b.t * (sin_theta * std::cos(phi)) + b.b * (sin_theta * std::sin(phi)) + n * cos_theta;
}

TEST(Bsdf, lambert_value_and_density_integrate_over_the_hemisphere) {
  const glm::vec3 n = glm::normalize(glm::vec3(0.3f, -0.5f, 0.8f));
  const glm::vec3 rho(0.8f, 0.5f, 0.2f);
  const Bsdf b = Bsdf::lambert(rho, n);
  // Midpoint quadrature in (cos theta, phi): d omega = d cos d phi.
  constexpr int kCos = 400, kPhi = 400;
  double pdf_sum = 0.0, albedo = 0.0;
  for (int i = 0; i < kCos; ++i) {
    for (int j = 0; j < kPhi; ++j) {
      const float c = (static_cast<float>(i) + 0.5f) / kCos;
      const float phi = 2.0f * kPi * (static_cast<float>(j) + 0.5f) / kPhi;
      const glm::vec3 wi = spherical(c, phi, n);
      const double d_omega = (1.0 / kCos) * (2.0 * std::numbers::pi / kPhi);
      pdf_sum += b.pdf(wi) * d_omega;
      albedo += b.f(wi).x * glm::dot(wi, n) * d_omega;
    }
  }
  EXPECT_NEAR(pdf_sum, 1.0, 1e-4);  // the quadrature of a linear function of cos: exact to rounding
  EXPECT_NEAR(albedo, 0.8, 1e-4);   // the integral of f cos is the albedo (energy conservation)
  EXPECT_EQ(b.f(-n), glm::vec3(0.0f));  // nothing below the surface
  EXPECT_FALSE(b.is_delta());
}

// Mitsuba-style: sample() draws directions whose histogram over equal-area
// cells in (cos theta, phi) matches what pdf() integrates to in each cell.
TEST(Bsdf, lambert_sampling_matches_its_density_chi_square) {
  const glm::vec3 n = glm::normalize(glm::vec3(-0.2f, 0.9f, 0.1f));
  const glm::vec3 white(1.0f);
  const Bsdf b = Bsdf::lambert(white, n);
  const Basis basis = tangent_basis(n);
  constexpr int kCos = 10, kPhi = 20, kSamples = 200000;
  std::vector<double> observed(kCos * kPhi, 0.0);
  std::mt19937 gen(7);
  std::uniform_real_distribution<float> u01(0.0f, 1.0f);
  for (int s = 0; s < kSamples; ++s) {
    const BsdfSample smp = b.sample(glm::vec3(0.0f, 0.0f, -1.0f), 0.0f, glm::vec2(u01(gen), u01(gen)));
    ASSERT_NEAR(glm::length(smp.wi), 1.0f, 1e-5f);
    const float c = glm::dot(smp.wi, n);
    ASSERT_GE(c, 0.0f);
    EXPECT_NEAR(smp.pdf, b.pdf(smp.wi), 1e-6f);
    const glm::vec3 w = smp.weight;
    EXPECT_EQ(w, glm::vec3(1.0f));  // f cos / pdf = albedo for the cosine lobe
    float phi = std::atan2(glm::dot(smp.wi, basis.b), glm::dot(smp.wi, basis.t));
    if (phi < 0.0f) phi += 2.0f * kPi;
    const int i = std::min(kCos - 1, static_cast<int>(c * kCos));
    const int j = std::min(kPhi - 1, static_cast<int>(phi / (2.0f * kPi) * kPhi));
    observed[static_cast<std::size_t>(i * kPhi + j)] += 1.0;
  }
  // Expected counts: the density's integral over a cell is
  // (c1^2 - c0^2) / 2 * (2 pi / kPhi) / pi = (c1^2 - c0^2) / kPhi.
  double chi2 = 0.0;
  for (int i = 0; i < kCos; ++i) {
    const double c0 = static_cast<double>(i) / kCos, c1 = static_cast<double>(i + 1) / kCos;
    const double expected = kSamples * (c1 * c1 - c0 * c0) / kPhi;
    for (int j = 0; j < kPhi; ++j) {
      const double d = observed[static_cast<std::size_t>(i * kPhi + j)] - expected;
      chi2 += d * d / expected;
    }
  }
  // 199 degrees of freedom: mean 199, sd ~20; 300 is p < 1e-5 for a correct
  // sampler (a fixed seed, so not flaky either way), while a sampler off by
  // a few per cent in any band is far past it.
  EXPECT_LT(chi2, 300.0) << "chi-square of cosine sampling against pdf()";
}

TEST(Bsdf, mixture_weight_is_f_cos_over_the_mixture_density) {
  const glm::vec3 n(0.0f, 0.0f, 1.0f);
  const glm::vec3 albedo(0.5f, 0.25f, 1.0f);
  const Bsdf b = Bsdf::lambert(albedo, n);
  const glm::vec3 wi = glm::normalize(glm::vec3(0.3f, 0.4f, 0.6f));
  const float mix = 0.5f * b.pdf(wi) + 0.5f * 2.0f;
  const glm::vec3 expect = b.f(wi) * glm::dot(wi, n) / mix;
  const glm::vec3 got = b.weight(wi, mix);
  for (int a = 0; a < 3; ++a) EXPECT_NEAR(got[a], expect[a], 1e-6f * expect[a]);
}

TEST(Bsdf, mirror_reflects_with_its_tint) {
  const glm::vec3 n(0.0f, 1.0f, 0.0f);
  const glm::vec3 tint(0.9f, 0.6f, 0.3f);
  const Bsdf b = Bsdf::mirror(tint, n);
  const glm::vec3 d = glm::normalize(glm::vec3(1.0f, -1.0f, 0.5f));
  const BsdfSample s = b.sample(d, 0.7f, glm::vec2(0.2f, 0.9f));
  EXPECT_TRUE(s.delta);
  EXPECT_TRUE(b.is_delta());
  EXPECT_NEAR(s.wi.x, d.x, 1e-6f);
  EXPECT_NEAR(s.wi.y, -d.y, 1e-6f);
  EXPECT_NEAR(s.wi.z, d.z, 1e-6f);
  EXPECT_EQ(s.weight, glm::vec3(0.9f, 0.6f, 0.3f));
  EXPECT_EQ(b.pdf(s.wi), 0.0f);
  EXPECT_EQ(b.f(s.wi), glm::vec3(0.0f));
}

TEST(Bsdf, dielectric_reflects_with_schlicks_probability_and_refracts_by_snell) {
  const glm::vec3 n(0.0f, 0.0f, 1.0f);
  const float eta1 = 1.0f, eta2 = 1.5f;
  const glm::vec3 tint(0.2f, 0.7f, 0.9f);
  const Bsdf b = Bsdf::course_dielectric(tint, n, eta1, eta2, true);
  const float theta1 = 1.1f;  // radians from the normal
  const glm::vec3 d(std::sin(theta1), 0.0f, -std::cos(theta1));
  // Schlick by hand (lecture 2): R0 = ((n1 - n2) / (n1 + n2))^2, R = R0 + (1 - R0)(1 - cos)^5.
  const double r0 = std::pow((1.0 - 1.5) / 2.5, 2.0);
  const double r = r0 + (1.0 - r0) * std::pow(1.0 - std::cos(1.1), 5.0);
  constexpr int kN = 100000;
  int reflected = 0;
  for (int i = 0; i < kN; ++i) {
    const float u = (static_cast<float>(i) + 0.5f) / kN;  // stratified: the share is R to within 1 / kN
    const BsdfSample s = b.sample(d, u, glm::vec2(0.0f));
    ASSERT_TRUE(s.delta);
    if (!s.transmitted) {
      ++reflected;
      EXPECT_EQ(s.weight, glm::vec3(1.0f));
    } else {
      EXPECT_EQ(s.weight, glm::vec3(0.2f, 0.7f, 0.9f));  // entering: tinted
      const double sin2 = std::sqrt(s.wi.x * s.wi.x + s.wi.y * s.wi.y);
      EXPECT_NEAR(sin2, std::sin(1.1) / 1.5, 1e-5);  // Snell
      EXPECT_LT(s.wi.z, 0.0f);
    }
  }
  EXPECT_NEAR(static_cast<double>(reflected) / kN, r, 2.0 / kN);
  // From inside past the critical angle (asin(1 / 1.5) = 0.73): always reflected.
  const glm::vec3 clear(1.0f);
  const Bsdf inside = Bsdf::course_dielectric(clear, n, 1.5f, 1.0f, false);
  for (float u : {0.0f, 0.5f, 0.999f}) {
    const BsdfSample s = inside.sample(d, u, glm::vec2(0.0f));
    EXPECT_FALSE(s.transmitted);
    EXPECT_NEAR(s.wi.z, -d.z, 1e-6f);
  }
}

TEST(Bsdf, make_bsdf_maps_the_course_materials) {
  Hit hit;
  hit.normal = hit.shading = glm::vec3(0.0f, 1.0f, 0.0f);
  Object obj;
  obj.color = glm::vec3(0.1f, 0.2f, 0.3f);
  obj.ior = 1.33f;
  obj.material = Material::diffuse;
  EXPECT_EQ(make_bsdf(obj, hit).kind(), BsdfKind::lambert);
  obj.material = Material::metallic;
  EXPECT_EQ(make_bsdf(obj, hit).kind(), BsdfKind::mirror);
  obj.material = Material::dielectric;
  hit.inside = false;
  Bsdf g = make_bsdf(obj, hit);
  EXPECT_EQ(g.kind(), BsdfKind::course_dielectric);
  EXPECT_EQ(g.eta1(), 1.0f);
  EXPECT_EQ(g.eta2(), 1.33f);
  EXPECT_TRUE(g.tints_transmission());
  hit.inside = true;
  g = make_bsdf(obj, hit);
  EXPECT_EQ(g.eta1(), 1.33f);
  EXPECT_EQ(g.eta2(), 1.0f);
  EXPECT_FALSE(g.tints_transmission());
  EXPECT_EQ(g.color(), obj.color);
}

}  // namespace
}  // namespace rt::test
