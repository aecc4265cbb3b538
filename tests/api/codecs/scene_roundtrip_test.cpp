// Both encoders write what their decoder reads back as the very same Scene:
// for every course scene, and for seeded random scenes whose floats are
// awkward (tiny, huge, many digits).

#include <cmath>
#include <random>
#include <string>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "api/codecs/scene_codec.h"
#include "api/codecs/scene_json.h"
#include "api/codecs/scene_text.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

using api::decode_json_scene;
using api::decode_text_scene;
using api::encode_json_scene;
using api::encode_text_scene;

class CourseRoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(CourseRoundTrip, text) {
  const auto scene = load_course_scene(GetParam());
  ASSERT_TRUE(scene);
  const std::string text = encode_text_scene(*scene);
  EXPECT_EQ(api::sniff_encoding(text), api::SceneEncoding::text);
  api::DecodeOptions strict;
  strict.strict = true;  // the encoder writes nothing a strict reader would skip
  const api::SceneDecode back = decode_text_scene(text, strict);
  ASSERT_TRUE(back.ok()) << describe_errors(back) << text;
  EXPECT_TRUE(back.warnings.empty());
  expect_scenes_equal(*back.scene, *scene, GetParam());
}

TEST_P(CourseRoundTrip, json) {
  const auto scene = load_course_scene(GetParam());
  ASSERT_TRUE(scene);
  const std::string text = encode_json_scene(*scene).dump();
  EXPECT_EQ(api::sniff_encoding(text), api::SceneEncoding::json);
  const api::SceneDecode back = decode_json_scene(text);
  ASSERT_TRUE(back.ok()) << describe_errors(back) << text;
  expect_scenes_equal(*back.scene, *scene, GetParam());
  // The dump is canonical: encoding the decoded scene again gives the same bytes.
  EXPECT_EQ(encode_json_scene(*back.scene).dump(), text);
}

TEST_P(CourseRoundTrip, text_to_json_to_text) {
  const auto scene = load_course_scene(GetParam());
  ASSERT_TRUE(scene);
  const api::SceneDecode via_json = decode_json_scene(encode_json_scene(*scene).dump(2));
  ASSERT_TRUE(via_json.ok()) << describe_errors(via_json);
  EXPECT_EQ(encode_text_scene(*via_json.scene), encode_text_scene(*scene));
}

INSTANTIATE_TEST_SUITE_P(Course, CourseRoundTrip, ::testing::ValuesIn(course_scene_names()),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                           std::string n = p.param;
                           for (char& c : n) {
                             if (c == '-') c = '_';
                           }
                           return n;
                         });

// Floats spread over many magnitudes and with full 9-digit precision, the
// cases where a shortest-decimal printer and a double-based reader could
// disagree by one ulp.
class RandomScenes {
 public:
  explicit RandomScenes(std::uint32_t seed) : gen_(seed) {}

  float any() {
    const float mantissa = std::uniform_real_distribution<float>(-1.0f, 1.0f)(gen_);
    const int exponent = std::uniform_int_distribution<int>(-40, 37)(gen_);
    return mantissa * std::pow(10.0f, static_cast<float>(exponent));
  }
  float positive() {
    float v = 0.0f;
    while (!(v > 0.0f)) v = std::fabs(any());
    return v;
  }
  glm::vec3 vec() { return {any(), any(), any()}; }
  glm::vec3 nonzero() {
    glm::vec3 v(0.0f);
    while (v == glm::vec3(0.0f)) v = vec();
    return v;
  }
  int pick(int lo, int hi) { return std::uniform_int_distribution<int>(lo, hi)(gen_); }

  // A whitted scene: the text format has no integrator command, so a flat
  // scene with lights or a ray depth cannot be written as text at all.
  Scene scene() {
    Scene s;
    s.width = pick(1, 4000);
    s.height = pick(1, 4000);
    s.background = vec();
    s.ray_depth = pick(1, 64);
    s.ambient = vec();
    s.camera.position = vec();
    s.camera.right = nonzero();
    s.camera.up = nonzero();
    s.camera.forward = nonzero();
    s.camera.fov_x = std::uniform_real_distribution<float>(0.01f, 3.1f)(gen_);
    for (int i = pick(1, 4); i > 0; --i) {
      Light l;
      l.type = pick(0, 1) == 0 ? LightType::directional : LightType::point;
      l.intensity = vec();
      if (l.type == LightType::directional) {
        l.direction = nonzero();
      } else {
        l.position = vec();
        l.attenuation = {positive(), positive(), positive()};
      }
      s.lights.push_back(l);
    }
    for (int i = pick(1, 6); i > 0; --i) {
      Object o;
      o.shape = static_cast<ShapeType>(pick(0, 2));
      o.size = o.shape == ShapeType::plane ? nonzero() : glm::vec3(positive(), positive(), positive());
      o.position = vec();
      o.rotation = glm::quat(any(), any(), any(), any());
      if (o.rotation == glm::quat(0.0f, 0.0f, 0.0f, 0.0f)) o.rotation.w = 1.0f;
      o.color = vec();
      o.material = static_cast<Material>(pick(0, 2));
      // The IOR matters only for dielectrics, but it is part of the Scene either way.
      o.ior = positive();
      s.objects.push_back(o);
    }
    return s;
  }

 private:
  std::mt19937 gen_;
};

TEST(RandomRoundTrip, text_and_json_read_back_the_same_floats) {
  RandomScenes rnd(4242u);
  for (int i = 0; i < 300; ++i) {
    const Scene s = rnd.scene();
    const std::string context = "random scene " + std::to_string(i);
    const api::SceneDecode t = decode_text_scene(encode_text_scene(s));
    ASSERT_TRUE(t.ok()) << context << "\n" << describe_errors(t) << encode_text_scene(s);
    expect_scenes_equal(*t.scene, s, context + " (text)");
    const api::SceneDecode j = decode_json_scene(encode_json_scene(s).dump());
    ASSERT_TRUE(j.ok()) << context << "\n" << describe_errors(j);
    expect_scenes_equal(*j.scene, s, context + " (json)");
    if (HasFailure()) return;
  }
}

// Flat scenes round-trip through text when they carry nothing the text
// format can only express by switching to whitted.
TEST(RandomRoundTrip, flat_scene_through_text) {
  RandomScenes rnd(7u);
  Scene s = rnd.scene();
  s.integrator = Integrator::flat;
  s.lights.clear();
  s.ray_depth = 8;
  s.ambient = glm::vec3(0.0f);
  const api::SceneDecode t = decode_text_scene(encode_text_scene(s));
  ASSERT_TRUE(t.ok()) << describe_errors(t);
  expect_scenes_equal(*t.scene, s, "flat");
  const api::SceneDecode j = decode_json_scene(encode_json_scene(s).dump());
  ASSERT_TRUE(j.ok()) << describe_errors(j);
  expect_scenes_equal(*j.scene, s, "flat (json)");
}

}  // namespace
}  // namespace rt::test
