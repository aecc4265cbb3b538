// specular_lanes() gives optics::reflect / refract / schlick's bits, and
// spawn_ray()'s origins, in every lane: random directions, normals and
// indices on both sides of the surface, total internal reflection included
// (the lanes' direction is then unused), a grazing ray (cos = 0) and a
// NaN normal (its lane must still agree on "not total internal", and give NaNs).

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>

#include <glm/geometric.hpp>

#include <gtest/gtest.h>

#include "core/materials/optics.h"
#include "core/geometry/ray.h"
#include "core/materials/specular_lanes.h"

namespace rt::test {
namespace {

// The bits, with every NaN as one value: which NaN an operation returns
// depends on its operands' order, which the compiler may swap.
std::uint32_t bits(float f) { return std::isnan(f) ? 0x7fc00000u : std::bit_cast<std::uint32_t>(f); }

TEST(SpecularLanes, every_lane_is_reflect_refract_and_schlick) {
  std::mt19937 gen(1515);
  std::uniform_real_distribution<float> unit(-1.0f, 1.0f), coord(-50.0f, 50.0f), ior(1.0f, 2.5f);
  int checked = 0, total_internal = 0;
  for (int round = 0; round < 20000; ++round) {
    glm::vec3 d[4], n[4], p[4];
    float eta1[4], eta2[4];
    for (int l = 0; l < 4; ++l) {
      d[l] = glm::normalize(glm::vec3(unit(gen), unit(gen), unit(gen)) + glm::vec3(0.0f, 0.0f, 1e-3f));
      n[l] = glm::normalize(glm::vec3(unit(gen), unit(gen), unit(gen)) + glm::vec3(1e-3f, 0.0f, 0.0f));
      if (glm::dot(n[l], d[l]) > 0.0f) n[l] = -n[l];  // facing the ray, as a Hit's shading normal does
      p[l] = {coord(gen), coord(gen), coord(gen)};
      const float i = ior(gen);
      const bool inside = (round + l) % 2 == 0;
      eta1[l] = inside ? i : 1.0f;
      eta2[l] = inside ? 1.0f : i;
    }
    if (round % 101 == 3) n[1] = glm::normalize(glm::vec3(-d[1].y, d[1].x, 0.0f));  // grazing: cos = 0
    if (round % 211 == 5) n[2] = glm::vec3(std::numeric_limits<float>::quiet_NaN());
    lanes::F4 dl[3], nl[3], pl[3];
    for (int a = 0; a < 3; ++a) {
      dl[a] = lanes::F4{_mm_setr_ps(d[0][a], d[1][a], d[2][a], d[3][a])};
      nl[a] = lanes::F4{_mm_setr_ps(n[0][a], n[1][a], n[2][a], n[3][a])};
      pl[a] = lanes::F4{_mm_setr_ps(p[0][a], p[1][a], p[2][a], p[3][a])};
    }
    const SpecularArrays s =
        to_arrays(specular_lanes(dl, nl, pl, lanes::F4{_mm_loadu_ps(eta1)}, lanes::F4{_mm_loadu_ps(eta2)}));
    const auto& refl = s.reflected;
    const auto& refl_o = s.reflected_origin;
    const auto& refr = s.refracted;
    const auto& refr_o = s.refracted_origin;
    const auto& k = s.k;
    const int tir = s.total_internal;
    for (int l = 0; l < 4; ++l) {
      const glm::vec3 r = optics::reflect(d[l], n[l]);
      const glm::vec3 ro = spawn_ray(p[l], r, r).origin;
      const optics::Refraction want = optics::refract(d[l], n[l], eta1[l] / eta2[l]);
      for (int a = 0; a < 3; ++a) {
        ASSERT_EQ(bits(refl[a][l]), bits(r[a])) << "round " << round << " lane " << l;
        ASSERT_EQ(bits(refl_o[a][l]), bits(ro[a])) << "round " << round << " lane " << l;
      }
      ASSERT_EQ(((tir >> l) & 1) != 0, want.total_internal) << "round " << round << " lane " << l;
      ++checked;
      if (want.total_internal) {
        ++total_internal;
        continue;
      }
      const glm::vec3 to = spawn_ray(p[l], want.direction, want.direction).origin;
      for (int a = 0; a < 3; ++a) {
        ASSERT_EQ(bits(refr[a][l]), bits(want.direction[a])) << "round " << round << " lane " << l;
        ASSERT_EQ(bits(refr_o[a][l]), bits(to[a])) << "round " << round << " lane " << l;
      }
      ASSERT_EQ(bits(k[l]), bits(optics::schlick(want.cos_theta1, eta1[l], eta2[l])))
          << "round " << round << " lane " << l;
    }
  }
  EXPECT_EQ(checked, 80000);
  EXPECT_GT(total_internal, 5000) << "rays leaving the denser medium should reflect totally";
  EXPECT_LT(total_internal, 40000);
}

}  // namespace
}  // namespace rt::test
