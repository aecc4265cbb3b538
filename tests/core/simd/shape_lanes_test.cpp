// The shape tests of core/simd/lanes.h, written once over the lane width and the
// lane source, against core/geometry/shapes.h's scalar reference tests composed as
// World once used them: lane by lane the same bits for width 1 (F1, World's
// single-ray planes and one-object leaves), width 4 with one
// object and a ray a lane (Broadcast<F4>) and width 4 with one ray and an
// object a lane (BlockLanes, the object tree's leaves). Width 8 (F8) lives
// in world_avx2.cpp only; tests/core/geometry/property_test.cpp's Packets tests
// hold it to the tree's answers. Seeded; a few thousand rays.

#include <bit>
#include <cstdint>
#include <cstring>
#include <random>

#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>

#include <gtest/gtest.h>

#include "core/geometry/interval.h"
#include "core/simd/lanes.h"
#include "core/geometry/shapes.h"

namespace rt {
namespace {

using lanes::F1;
using lanes::F4;

std::uint32_t bits(float f) { return std::bit_cast<std::uint32_t>(f); }

struct Object {
  ShapeType shape;
  glm::mat3 to_local;
  glm::vec3 position, size;
  float m[9];  // m[c * 3 + r] = to_local[c][r], as lanes::ShapeRef reads it

  [[nodiscard]] lanes::ShapeRef ref() const { return {m, &position.x, &size.x, shape}; }
};

// What World computes for one ray and one object with the scalar tests.
float scalar_t(const Object& o, const glm::vec3& origin, const glm::vec3& d, Interval range) {
  const glm::vec3 w = origin - o.position;
  switch (o.shape) {
    case ShapeType::plane: return shapes::intersect_plane(o.size, w, d, range);
    case ShapeType::ellipsoid: return shapes::intersect_ellipsoid(o.size, o.to_local * w, o.to_local * d, range);
    default: return shapes::intersect_box(o.size, o.to_local * w, 1.0f / (o.to_local * d), range);
  }
}

template <class V, class S>
V lanes_t(ShapeType shape, const S& src, const V* o, const V* d, V t_min, V t_max) {
  switch (shape) {
    case ShapeType::plane: return lanes::plane_lanes(src, o, d, t_min, t_max);
    case ShapeType::ellipsoid: return lanes::ellipsoid_lanes(src, o, d, t_min, t_max);
    default: return lanes::box_lanes(src, o, d, t_min, t_max);
  }
}

class Gen {
 public:
  explicit Gen(std::uint32_t seed) : gen_(seed) {}
  float u(float lo, float hi) { return std::uniform_real_distribution<float>(lo, hi)(gen_); }
  glm::vec3 v(float lo, float hi) { return {u(lo, hi), u(lo, hi), u(lo, hi)}; }
  // A direction, sometimes with exact zero components (a box's 1 / 0 = inf).
  glm::vec3 direction() {
    glm::vec3 d = v(-1.0f, 1.0f);
    const int zero = static_cast<int>(u(0.0f, 6.0f));
    if (zero < 3) d[zero] = 0.0f;
    if (d == glm::vec3(0.0f)) d.x = 1.0f;
    return d;
  }
  Object object(ShapeType shape) {
    Object o{};
    o.shape = shape;
    const glm::quat q = glm::normalize(glm::quat(u(-1, 1), u(-1, 1), u(-1, 1), u(-1, 1)));
    o.to_local = glm::transpose(glm::mat3_cast(q));
    o.position = v(-2.0f, 2.0f);
    o.size = shape == ShapeType::plane ? glm::normalize(v(-1.0f, 1.0f))
             : shape == ShapeType::ellipsoid ? 1.0f / v(0.2f, 1.5f)
                                             : v(0.2f, 1.5f);
    for (int c = 0; c < 3; ++c) {
      for (int r = 0; r < 3; ++r) o.m[c * 3 + r] = o.to_local[c][r];
    }
    return o;
  }

 private:
  std::mt19937 gen_;
};

constexpr ShapeType kShapes[] = {ShapeType::plane, ShapeType::ellipsoid, ShapeType::box};

TEST(ShapeLanes, width_one_and_four_ray_lanes_match_the_scalar_tests_bit_for_bit) {
  Gen g(16);
  int hits = 0;
  for (const ShapeType shape : kShapes) {
    for (int i = 0; i < 1000; ++i) {
      const Object obj = g.object(shape);
      const float t_max = i % 3 == 0 ? g.u(0.5f, 8.0f) : Interval{}.max;
      glm::vec3 o[4], d[4];
      F4 o4[3], d4[3];
      float lane_o[3][4], lane_d[3][4];
      for (int l = 0; l < 4; ++l) {
        o[l] = g.v(-4.0f, 4.0f);
        d[l] = g.direction();
        for (int a = 0; a < 3; ++a) {
          lane_o[a][l] = o[l][a];
          lane_d[a][l] = d[l][a];
        }
      }
      for (int a = 0; a < 3; ++a) {
        o4[a] = F4{_mm_loadu_ps(lane_o[a])};
        d4[a] = F4{_mm_loadu_ps(lane_d[a])};
      }
      alignas(16) float t4[4];
      store(t4, lanes_t(shape, lanes::Broadcast<F4>{obj.ref()}, o4, d4, F4::zero(), F4::splat(t_max)));
      for (int l = 0; l < 4; ++l) {
        const float want = scalar_t(obj, o[l], d[l], Interval{0.0f, t_max});
        const F1 o1[3] = {{o[l].x}, {o[l].y}, {o[l].z}}, d1[3] = {{d[l].x}, {d[l].y}, {d[l].z}};
        const F1 t1 = lanes_t(shape, lanes::Broadcast<F1>{obj.ref()}, o1, d1, F1::zero(), F1::splat(t_max));
        ASSERT_EQ(bits(t1.v), bits(want)) << "shape " << static_cast<int>(shape) << " case " << i << " lane " << l;
        ASSERT_EQ(bits(t4[l]), bits(want)) << "shape " << static_cast<int>(shape) << " case " << i << " lane " << l;
        hits += want < t_max ? 1 : 0;
      }
    }
  }
  EXPECT_GT(hits, 1000);  // the rays are not all misses
}

TEST(ShapeLanes, object_lanes_of_a_block_match_the_scalar_tests_bit_for_bit) {
  Gen g(61);
  int hits = 0;
  for (const ShapeType shape : {ShapeType::ellipsoid, ShapeType::box}) {
    for (int i = 0; i < 1000; ++i) {
      Object objs[4];
      lanes::Block4 block{};
      float m[9][4], p[3][4], s[3][4];
      const int used = 1 + i % 4;  // unused lanes: NaN position, a miss for every ray
      for (int l = 0; l < 4; ++l) {
        objs[l] = g.object(shape);
        for (int k = 0; k < 9; ++k) m[k][l] = objs[l].m[k];
        for (int a = 0; a < 3; ++a) {
          p[a][l] = l < used ? objs[l].position[a] : __builtin_nanf("");
          s[a][l] = objs[l].size[a];
        }
      }
      for (int k = 0; k < 9; ++k) block.m[k] = _mm_loadu_ps(m[k]);
      for (int a = 0; a < 3; ++a) {
        block.position[a] = _mm_loadu_ps(p[a]);
        block.size[a] = _mm_loadu_ps(s[a]);
      }
      const glm::vec3 o = g.v(-4.0f, 4.0f), d = g.direction();
      const float t_max = i % 3 == 0 ? g.u(0.5f, 8.0f) : Interval{}.max;
      const F4 o4[3] = {F4::splat(o.x), F4::splat(o.y), F4::splat(o.z)};
      const F4 d4[3] = {F4::splat(d.x), F4::splat(d.y), F4::splat(d.z)};
      alignas(16) float t4[4];
      store(t4, lanes_t(shape, lanes::BlockLanes{block}, o4, d4, F4::zero(), F4::splat(t_max)));
      for (int l = 0; l < 4; ++l) {
        const float want = l < used ? scalar_t(objs[l], o, d, Interval{0.0f, t_max}) : shapes::kMiss;
        ASSERT_EQ(bits(t4[l]), bits(want)) << "shape " << static_cast<int>(shape) << " case " << i << " lane " << l;
        hits += want < t_max ? 1 : 0;
      }
    }
  }
  EXPECT_GT(hits, 100);  // the rays are not all misses
}

}  // namespace
}  // namespace rt
