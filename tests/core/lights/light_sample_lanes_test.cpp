// sample_light_lanes() gives sample_light()'s bits in every lane: random
// hits and lights, point and directional, including a point light on the
// hit itself (0 / 0: NaN lanes must match too, bit for bit).

#include <bit>
#include <cstdint>
#include <random>

#include <glm/geometric.hpp>

#include <gtest/gtest.h>

#include "core/lights/light_sample_lanes.h"

namespace rt::test {
namespace {

std::uint32_t bits(float f) { return std::bit_cast<std::uint32_t>(f); }

TEST(LightSampleLanes, every_lane_is_sample_light) {
  std::mt19937 gen(4242);
  std::uniform_real_distribution<float> coord(-20.0f, 20.0f), unit(-1.0f, 1.0f), pos(0.0f, 3.0f);
  int checked = 0, behind = 0;
  for (int round = 0; round < 20000; ++round) {
    Light light;
    light.type = round % 3 == 0 ? LightType::directional : LightType::point;
    light.intensity = {pos(gen), pos(gen), pos(gen)};
    light.direction = glm::normalize(glm::vec3(unit(gen), unit(gen), unit(gen)) + glm::vec3(0.0f, 0.0f, 1e-3f));
    light.position = {coord(gen), coord(gen), coord(gen)};
    light.attenuation = {pos(gen), pos(gen) * 0.1f, pos(gen) * 0.01f};
    Hit hits[4];
    for (Hit& h : hits) {
      h.point = {coord(gen), coord(gen), coord(gen)};
      h.normal = glm::normalize(glm::vec3(unit(gen), unit(gen), unit(gen)) + glm::vec3(1e-3f, 0.0f, 0.0f));
      h.shading = h.normal;  // what sample_light() lights by
    }
    if (round % 97 == 1) hits[2].point = light.position;  // r = 0
    lanes::F4 p[3], n[3];
    for (int a = 0; a < 3; ++a) {
      p[a] = lanes::F4{_mm_setr_ps(hits[0].point[a], hits[1].point[a], hits[2].point[a], hits[3].point[a])};
      n[a] = lanes::F4{_mm_setr_ps(hits[0].normal[a], hits[1].normal[a], hits[2].normal[a], hits[3].normal[a])};
    }
    const LightSampleLanes lanes = sample_light_lanes(light, p, n);
    alignas(16) float l[3][4], t[4], c[4], term[3][4];
    for (int a = 0; a < 3; ++a) {
      _mm_store_ps(l[a], lanes.l[a].v);
      _mm_store_ps(term[a], lanes.term[a].v);
    }
    _mm_store_ps(t, lanes.t_max.v);
    _mm_store_ps(c, lanes.cos_theta.v);
    for (int lane = 0; lane < 4; ++lane) {
      const LightSample s = sample_light(light, hits[lane]);
      for (int a = 0; a < 3; ++a) {
        ASSERT_EQ(bits(l[a][lane]), bits(s.l[a])) << "round " << round << " lane " << lane << " l[" << a << "]";
        ASSERT_EQ(bits(term[a][lane]), bits(s.term[a])) << "round " << round << " lane " << lane << " term[" << a << "]";
      }
      ASSERT_EQ(bits(t[lane]), bits(s.t_max)) << "round " << round << " lane " << lane;
      ASSERT_EQ(bits(c[lane]), bits(s.cos_theta)) << "round " << round << " lane " << lane;
      behind += s.cos_theta <= 0.0f ? 1 : 0;
      ++checked;
    }
  }
  EXPECT_EQ(checked, 80000);
  EXPECT_GT(behind, 10000) << "some lights should be behind their surfaces";
}

}  // namespace
}  // namespace rt::test
