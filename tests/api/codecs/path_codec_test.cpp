// Homework 3's scene commands in both codecs (SCENE.md §7, §8): SAMPLES /
// "samples", EMISSION / "emission", "integrator": "path", the text rule that
// picks path, the samples limit, and round trips of the path scenes.

#include <string>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "api/codecs/scene_json.h"
#include "api/codecs/scene_text.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

const std::string kHeader =
    "DIMENSIONS 8 6\n"
    "CAMERA_POSITION 0 0 0\nCAMERA_RIGHT 1 0 0\nCAMERA_UP 0 1 0\nCAMERA_FORWARD 0 0 -1\nCAMERA_FOV_X 1\n"
    "NEW_PRIMITIVE\nBOX 1 1 1\nPOSITION 0 0 -5\n";

Integrator integrator_of(const std::string& extra) {
  const api::SceneDecode d = api::decode_text_scene(kHeader + extra);
  EXPECT_TRUE(d.ok()) << describe_errors(d);
  return d.ok() ? d.scene->integrator : Integrator::whitted;
}

TEST(PathCodecs, text_rule_picks_path_before_flat) {
  EXPECT_EQ(integrator_of(""), Integrator::flat);
  EXPECT_EQ(integrator_of("SAMPLES 4\n"), Integrator::path);
  EXPECT_EQ(integrator_of("EMISSION 1 2 3\n"), Integrator::path);
  EXPECT_EQ(integrator_of("RAY_DEPTH 3\nSAMPLES 4\n"), Integrator::path);  // RAY_DEPTH is also homework 3's
  EXPECT_EQ(integrator_of("RAY_DEPTH 3\n"), Integrator::whitted);
  EXPECT_EQ(integrator_of("SAMPLES 4\nAMBIENT_LIGHT 1 1 1\n"), Integrator::whitted);
  EXPECT_EQ(integrator_of("EMISSION 1 1 1\nNEW_LIGHT\nLIGHT_DIRECTION 0 1 0\nLIGHT_INTENSITY 1 1 1\n"),
            Integrator::whitted);
}

TEST(PathCodecs, text_values) {
  const api::SceneDecode d = api::decode_text_scene(kHeader + "EMISSION 0.5 1 2.5\nSAMPLES 64\n");
  ASSERT_TRUE(d.ok()) << describe_errors(d);
  EXPECT_EQ(d.scene->samples, 64);
  EXPECT_EQ(d.scene->objects.at(0).emission, glm::vec3(0.5f, 1.0f, 2.5f));
}

// The course's renderer leaves a primitive without COLOR black (practice3_3's
// light: see api/codecs/scene_text.cpp); homework 1 and 2 scenes keep white.
TEST(PathCodecs, text_color_defaults_to_black_when_path_traced) {
  const auto color = [](const std::string& extra) {
    const api::SceneDecode d = api::decode_text_scene(kHeader + extra);
    EXPECT_TRUE(d.ok()) << describe_errors(d);
    return d.ok() ? d.scene->objects.at(0).color : glm::vec3(-1.0f);
  };
  EXPECT_EQ(color("EMISSION 1 1 1\n"), glm::vec3(0.0f));
  EXPECT_EQ(color("SAMPLES 4\nCOLOR 0.5 0.25 1\n"), glm::vec3(0.5f, 0.25f, 1.0f));
  EXPECT_EQ(color("RAY_DEPTH 4\n"), glm::vec3(1.0f));
  EXPECT_EQ(color(""), glm::vec3(1.0f));
}

TEST(PathCodecs, text_errors_name_the_line) {
  const auto fails = [](const std::string& extra, const std::string& what, bool over_limit = false) {
    const api::SceneDecode d = api::decode_text_scene(kHeader + extra);
    ASSERT_FALSE(d.ok()) << extra;
    EXPECT_EQ(d.errors.at(0).line, 10) << extra;
    EXPECT_NE(d.errors.at(0).message.find(what), std::string::npos) << d.errors.at(0).message;
    EXPECT_EQ(d.over_limit, over_limit) << extra;
  };
  fails("SAMPLES 0\n", "SAMPLES");
  fails("SAMPLES 2.5\n", "SAMPLES");
  fails("SAMPLES 1e9\n", "limit", true);
  fails("EMISSION 1 1\n", "EMISSION needs 3");
  fails("EMISSION 1 x 1\n", "not a number");
  const api::SceneDecode before = api::decode_text_scene("EMISSION 1 1 1\n" + kHeader);
  ASSERT_FALSE(before.ok());
  EXPECT_EQ(before.errors.at(0).line, 1);
}

TEST(PathCodecs, samples_limit_is_configurable) {
  api::DecodeOptions o;
  o.limits.max_samples = 16;
  EXPECT_TRUE(api::decode_text_scene(kHeader + "SAMPLES 16\n", o).ok());
  const api::SceneDecode d = api::decode_text_scene(kHeader + "SAMPLES 17\n", o);
  EXPECT_FALSE(d.ok());
  EXPECT_TRUE(d.over_limit);
  nlohmann::json j = api::encode_json_scene(*api::decode_text_scene(kHeader + "SAMPLES 17\n").scene);
  const api::SceneDecode jd = api::decode_json_scene(j.dump(), o);
  ASSERT_FALSE(jd.ok());
  EXPECT_EQ(jd.errors.at(0).pointer, "/samples");
  EXPECT_TRUE(jd.over_limit);
}

TEST(PathCodecs, json_keys) {
  const api::SceneDecode t = api::decode_text_scene(kHeader + "EMISSION 0.5 1 2.5\nSAMPLES 64\nRAY_DEPTH 5\n");
  ASSERT_TRUE(t.ok());
  const nlohmann::json j = api::encode_json_scene(*t.scene);
  EXPECT_EQ(j.at("integrator"), "path");
  EXPECT_EQ(j.at("samples"), 64);
  EXPECT_EQ(j.at("objects").at(0).at("emission"), nlohmann::json::array({0.5, 1.0, 2.5}));
  // Defaults are left out, so older scenes keep their canonical bytes.
  const nlohmann::json flat = api::encode_json_scene(*api::decode_text_scene(kHeader).scene);
  EXPECT_FALSE(flat.contains("samples"));
  EXPECT_FALSE(flat.at("objects").at(0).contains("emission"));

  nlohmann::json bad = j;
  bad["samples"] = 0;
  EXPECT_EQ(api::decode_json_scene(bad.dump()).errors.at(0).pointer, "/samples");
  bad = j;
  bad["objects"][0]["emission"] = nlohmann::json::array({1, 2});
  EXPECT_EQ(api::decode_json_scene(bad.dump()).errors.at(0).pointer, "/objects/0/emission");
  bad = j;
  bad["integrator"] = "bidirectional";
  EXPECT_EQ(api::decode_json_scene(bad.dump()).errors.at(0).pointer, "/integrator");
}

class PathRoundTrip : public ::testing::TestWithParam<std::string> {};

TEST_P(PathRoundTrip, text_and_json) {
  const auto scene = load_course_scene(GetParam());
  ASSERT_TRUE(scene);
  EXPECT_EQ(scene->integrator, Integrator::path);
  EXPECT_EQ(scene->samples, 64);
  api::DecodeOptions strict;
  strict.strict = true;
  const api::SceneDecode text = api::decode_text_scene(api::encode_text_scene(*scene), strict);
  ASSERT_TRUE(text.ok()) << describe_errors(text);
  expect_scenes_equal(*text.scene, *scene, GetParam());
  EXPECT_EQ(text.scene->samples, scene->samples);
  const std::string dump = api::encode_json_scene(*scene).dump();
  const api::SceneDecode json = api::decode_json_scene(dump);
  ASSERT_TRUE(json.ok()) << describe_errors(json);
  expect_scenes_equal(*json.scene, *scene, GetParam());
  EXPECT_EQ(json.scene->samples, scene->samples);
  EXPECT_EQ(api::encode_json_scene(*json.scene).dump(), dump);  // canonical
  for (std::size_t i = 0; i < scene->objects.size(); ++i) {
    EXPECT_EQ(text.scene->objects[i].emission, scene->objects[i].emission) << i;
    EXPECT_EQ(json.scene->objects[i].emission, scene->objects[i].emission) << i;
  }
}

INSTANTIATE_TEST_SUITE_P(Course, PathRoundTrip, ::testing::Values("practice3_1", "practice3_2", "practice3_3"));

}  // namespace
}  // namespace rt::test
