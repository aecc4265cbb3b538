// The JSON scene encoding (SCENE.md §4): every error names the JSON Pointer
// of the offending value, limits come from DecodeOptions, and hostile input
// (deep nesting, overflowing numbers) is refused without crashing.

#include <string>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "api/codecs/scene_json.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

using api::DecodeOptions;
using api::SceneDecode;
using api::decode_json_scene;
using nlohmann::json;

// The example of SCENE.md §4.
const char* const kExample = R"({
  "width": 640, "height": 480,
  "background": [0, 0, 0.5],
  "integrator": "whitted",
  "ray_depth": 8,
  "ambient": [0.025, 0.025, 0.025],
  "camera": {"position": [0, 1.5, 0], "right": [1, 0, 0], "up": [0, 1, 0],
             "forward": [0, 0, -1], "fov_x": 1.5708},
  "lights": [
    {"type": "directional", "direction": [0.53, 0.80, 0.27], "intensity": [1, 1, 1]},
    {"type": "point", "position": [-1, 0.5, -2], "intensity": [0.1, 2, 0.1], "attenuation": [1, 0, 0.1]}
  ],
  "objects": [
    {"type": "ellipsoid", "radii": [2, 2, 2], "position": [-1, 1, -5], "color": [1, 0, 0]},
    {"type": "plane", "normal": [0, 1, 0], "color": [0, 1, 0], "material": "metallic"},
    {"type": "box", "half_size": [0.5, 0.5, 0.5], "position": [1.5, 2.5, -3],
     "rotation": [0.31246, 0.15623, 0.15623, 0.92388], "color": [1, 1, 0],
     "material": "dielectric", "ior": 1.5}
  ]
})";

json example() { return json::parse(kExample); }

SceneDecode decode(const json& j, const DecodeOptions& o = {}) { return decode_json_scene(j.dump(), o); }

std::string issues(const SceneDecode& d) {
  std::string s;
  for (const auto& e : d.errors) s += "  " + api::describe(e) + "\n";
  return s;
}

// The decode failed, and some error names `pointer` and says `reason`.
::testing::AssertionResult fails_at(const SceneDecode& d, const std::string& pointer, const std::string& reason) {
  if (d.ok()) return ::testing::AssertionFailure() << "decoded, expected an error at " << pointer;
  for (const auto& e : d.errors) {
    if (e.pointer == pointer && e.message.find(reason) != std::string::npos) return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "no error at '" << pointer << "' saying '" << reason << "'; errors:\n"
                                       << issues(d);
}

// The example with the number at `ptr` written as `literal` in the text
// (JSON values cannot hold 1e400 or NaN, so this edits the text itself).
std::string with_literal(const std::string& ptr, const std::string& literal) {
  json j = example();
  j[json::json_pointer(ptr)] = 123456.75;
  std::string text = j.dump();
  const auto at = text.find("123456.75");
  EXPECT_NE(at, std::string::npos);
  text.replace(at, 9, literal);
  return text;
}

TEST(SceneJson, example_decodes_every_field) {
  const SceneDecode d = decode_json_scene(kExample);
  ASSERT_TRUE(d.ok()) << issues(d);
  const Scene& s = *d.scene;
  EXPECT_EQ(s.width, 640);
  EXPECT_EQ(s.height, 480);
  expect_vec3_eq(s.background, {0.0f, 0.0f, 0.5f}, "background");
  EXPECT_EQ(s.integrator, Integrator::whitted);
  EXPECT_EQ(s.ray_depth, 8);
  expect_vec3_eq(s.ambient, glm::vec3(0.025f), "ambient");
  EXPECT_EQ(s.camera.fov_x, 1.5708f);
  ASSERT_EQ(s.lights.size(), 2u);
  EXPECT_EQ(s.lights[0].type, LightType::directional);
  expect_vec3_eq(s.lights[0].direction, {0.53f, 0.80f, 0.27f}, "direction");
  EXPECT_EQ(s.lights[1].type, LightType::point);
  expect_vec3_eq(s.lights[1].attenuation, {1.0f, 0.0f, 0.1f}, "attenuation");
  ASSERT_EQ(s.objects.size(), 3u);
  EXPECT_EQ(s.objects[0].shape, ShapeType::ellipsoid);
  EXPECT_EQ(s.objects[0].material, Material::diffuse);
  EXPECT_EQ(s.objects[0].rotation, glm::quat(1.0f, 0.0f, 0.0f, 0.0f));  // default
  EXPECT_EQ(s.objects[1].shape, ShapeType::plane);
  expect_vec3_eq(s.objects[1].position, glm::vec3(0.0f), "default position");
  EXPECT_EQ(s.objects[1].material, Material::metallic);
  EXPECT_EQ(s.objects[2].shape, ShapeType::box);
  EXPECT_EQ(s.objects[2].material, Material::dielectric);
  // [x, y, z, w] in JSON, w first in glm.
  EXPECT_EQ(s.objects[2].rotation, glm::quat(0.92388f, 0.31246f, 0.15623f, 0.15623f));
}

TEST(SceneJson, defaults_for_optional_fields) {
  const json j = {{"width", 2},
                  {"height", 1},
                  {"camera",
                   {{"position", {0, 0, 0}}, {"right", {1, 0, 0}}, {"up", {0, 1, 0}}, {"forward", {0, 0, -1}},
                    {"fov_x", 1}}},
                  {"lights", {{{"type", "point"}, {"position", {0, 0, 0}}, {"intensity", {1, 1, 1}}}}},
                  {"objects", {{{"type", "box"}, {"half_size", {1, 1, 1}}}}},
                  {"$schema", "https://example.invalid/scene.schema.json"}};
  const SceneDecode d = decode(j);
  ASSERT_TRUE(d.ok()) << issues(d);
  const Scene& s = *d.scene;
  EXPECT_EQ(s.integrator, Integrator::whitted);
  EXPECT_EQ(s.ray_depth, 8);
  expect_vec3_eq(s.background, glm::vec3(0.0f), "background");
  expect_vec3_eq(s.lights[0].attenuation, {1.0f, 0.0f, 0.0f}, "attenuation");
  expect_vec3_eq(s.objects[0].color, glm::vec3(1.0f), "color");
  EXPECT_EQ(s.objects[0].ior, 1.5f);
}

TEST(SceneJson, unknown_keys_are_named) {
  json j = example();
  j["objects"][2]["colour"] = {1, 1, 1};
  EXPECT_TRUE(fails_at(decode(j), "/objects/2/colour", "unknown key 'colour'"));
  j = example();
  j["fov"] = 1;
  EXPECT_TRUE(fails_at(decode(j), "/fov", "unknown key"));
  j = example();
  j["camera"]["fov_y"] = 1;
  EXPECT_TRUE(fails_at(decode(j), "/camera/fov_y", "unknown key"));
  j = example();
  j["lights"][0]["position"] = {0, 0, 0};  // not a key of a directional light
  EXPECT_TRUE(fails_at(decode(j), "/lights/0/position", "unknown key"));
  j = example();
  j["objects"][1]["radii"] = {1, 1, 1};  // not a key of a plane
  EXPECT_TRUE(fails_at(decode(j), "/objects/1/radii", "unknown key"));
  // RFC 6901 escaping of '/' and '~' in the key.
  j = example();
  j["a/b~c"] = 1;
  EXPECT_TRUE(fails_at(decode(j), "/a~1b~0c", "unknown key"));
}

TEST(SceneJson, wrong_types_are_named) {
  json j = example();
  j["width"] = "640";
  EXPECT_TRUE(fails_at(decode(j), "/width", "must be a number, not string"));
  j = example();
  j["objects"][0]["radii"][1] = "2";
  EXPECT_TRUE(fails_at(decode(j), "/objects/0/radii/1", "must be a number"));
  j = example();
  j["objects"][2]["half_size"] = {1, 2};
  EXPECT_TRUE(fails_at(decode(j), "/objects/2/half_size", "array of 3 numbers"));
  j = example();
  j["camera"]["fov_x"] = true;
  EXPECT_TRUE(fails_at(decode(j), "/camera/fov_x", "must be a number, not boolean"));
  j = example();
  j["camera"] = json::array();
  EXPECT_TRUE(fails_at(decode(j), "/camera", "must be an object"));
  j = example();
  j["lights"] = json::object();
  EXPECT_TRUE(fails_at(decode(j), "/lights", "must be an array"));
  j = example();
  j["objects"][1] = 5;
  EXPECT_TRUE(fails_at(decode(j), "/objects/1", "must be an object, not number"));
  j = example();
  j["objects"][1]["material"] = "glass";
  EXPECT_TRUE(fails_at(decode(j), "/objects/1/material", "\"metallic\""));
  j = example();
  j["objects"][0]["type"] = "sphere";
  EXPECT_TRUE(fails_at(decode(j), "/objects/0/type", "\"ellipsoid\""));
  j = example();
  j["lights"][1]["type"] = 1;
  EXPECT_TRUE(fails_at(decode(j), "/lights/1/type", "\"point\""));
  j = example();
  j["integrator"] = "bidirectional";
  EXPECT_TRUE(fails_at(decode(j), "/integrator", "\"whitted\", \"flat\" or \"path\""));
  j = example();
  j["objects"][2]["rotation"] = {0, 0, 1};
  EXPECT_TRUE(fails_at(decode(j), "/objects/2/rotation", "4 numbers"));
}

TEST(SceneJson, non_finite_and_overflowing_numbers_are_named) {
  // nlohmann refuses numbers that overflow a double while parsing; the error
  // must still name the value, and must not escape as an exception.
  SceneDecode d = decode_json_scene(with_literal("/objects/2/half_size/1", "1e400"));
  EXPECT_TRUE(fails_at(d, "/objects/2/half_size/1", "1e400"));
  d = decode_json_scene(with_literal("/camera/fov_x", "-1e400"));
  EXPECT_TRUE(fails_at(d, "/camera/fov_x", "1e400"));
  d = decode_json_scene(with_literal("/lights/1/intensity/0", "1e309"));
  EXPECT_TRUE(fails_at(d, "/lights/1/intensity/0", "1e309"));
  // A double, but no float.
  d = decode_json_scene(with_literal("/objects/0/position/2", "1e39"));
  EXPECT_TRUE(fails_at(d, "/objects/0/position/2", "out of the range of a 32-bit float"));
  // NaN and Infinity are not JSON.
  EXPECT_FALSE(decode_json_scene(with_literal("/objects/0/position/2", "NaN")).ok());
  EXPECT_FALSE(decode_json_scene(with_literal("/objects/0/position/2", "Infinity")).ok());
}

// Found by the scene_json fuzzer: 3.141592653589723 < pi as a double, but
// its float is above pi, so the accepted scene's canonical JSON did not decode.
TEST(SceneJson, fov_is_checked_as_the_stored_float) {
  for (const double v : {3.141592653589723, 1e-50}) {
    json j = example();
    j["camera"]["fov_x"] = v;
    EXPECT_TRUE(fails_at(decode(j), "/camera/fov_x", "between 0 and pi")) << v;
  }
  json j = example();
  j["camera"]["fov_x"] = 3.1415925;  // its float is below pi
  EXPECT_TRUE(decode(j).ok());
}

TEST(SceneJson, zero_vectors_are_named) {
  json j = example();
  j["camera"]["forward"] = {0, 0, 0};
  EXPECT_TRUE(fails_at(decode(j), "/camera/forward", "zero-length"));
  j = example();
  j["camera"]["up"] = {0, -0.0, 0};
  EXPECT_TRUE(fails_at(decode(j), "/camera/up", "zero-length"));
  j = example();
  j["lights"][0]["direction"] = {0, 0, 0};
  EXPECT_TRUE(fails_at(decode(j), "/lights/0/direction", "zero-length"));
  j = example();
  j["objects"][1]["normal"] = {0, 0, 0};
  EXPECT_TRUE(fails_at(decode(j), "/objects/1/normal", "zero-length"));
  j = example();
  j["objects"][2]["rotation"] = {0, 0, 0, 0};
  EXPECT_TRUE(fails_at(decode(j), "/objects/2/rotation", "zero quaternion"));
  j = example();
  j["lights"][1]["attenuation"] = {0, 0, 0};
  EXPECT_TRUE(fails_at(decode(j), "/lights/1/attenuation", "not all zero"));
}

TEST(SceneJson, non_positive_sizes_name_the_component) {
  json j = example();
  j["objects"][0]["radii"][1] = 0;
  EXPECT_TRUE(fails_at(decode(j), "/objects/0/radii/1", "greater than 0"));
  j = example();
  j["objects"][2]["half_size"][0] = -1;
  EXPECT_TRUE(fails_at(decode(j), "/objects/2/half_size/0", "greater than 0"));
  j = example();
  j["objects"][2]["ior"] = 0;
  EXPECT_TRUE(fails_at(decode(j), "/objects/2/ior", "greater than 0"));
  j = example();
  j["camera"]["fov_x"] = 3.5;
  EXPECT_TRUE(fails_at(decode(j), "/camera/fov_x", "between 0 and pi"));
  j = example();
  j["width"] = 0;
  const SceneDecode w = decode(j);
  EXPECT_TRUE(fails_at(w, "/width", "at least 1"));
  EXPECT_FALSE(w.over_limit);
  j = example();
  j["ray_depth"] = 2.5;
  EXPECT_TRUE(fails_at(decode(j), "/ray_depth", "whole number"));
}

TEST(SceneJson, required_fields_are_named) {
  json j = example();
  j.erase("width");
  EXPECT_TRUE(fails_at(decode(j), "/width", "is required"));
  j = example();
  j["camera"].erase("fov_x");
  EXPECT_TRUE(fails_at(decode(j), "/camera/fov_x", "is required"));
  j = example();
  j.erase("camera");
  EXPECT_TRUE(fails_at(decode(j), "/camera", "is required"));
  j = example();
  j["objects"][0].erase("radii");
  EXPECT_TRUE(fails_at(decode(j), "/objects/0/radii", "is required"));
  j = example();
  j["lights"][1].erase("intensity");
  EXPECT_TRUE(fails_at(decode(j), "/lights/1/intensity", "is required"));
}

TEST(SceneJson, every_error_is_reported_at_once) {
  json j = example();
  j["objects"][0]["radii"][1] = "x";
  j["objects"][2]["colour"] = 1;
  j["camera"]["forward"] = {0, 0, 0};
  const SceneDecode d = decode(j);
  EXPECT_TRUE(fails_at(d, "/objects/0/radii/1", "number"));
  EXPECT_TRUE(fails_at(d, "/objects/2/colour", "unknown key"));
  EXPECT_TRUE(fails_at(d, "/camera/forward", "zero-length"));
}

TEST(SceneJson, syntax_errors_and_non_objects) {
  const SceneDecode d = decode_json_scene(R"({"width": 640,, "height": 480})");
  ASSERT_FALSE(d.ok());
  ASSERT_FALSE(d.errors.empty());
  EXPECT_NE(d.errors[0].message.find("invalid JSON at byte"), std::string::npos) << issues(d);
  EXPECT_FALSE(decode_json_scene("").ok());
  EXPECT_FALSE(decode_json_scene(R"({"width": 640)").ok());
  EXPECT_TRUE(fails_at(decode_json_scene("[1, 2]"), "", "must be an object, not array"));
  EXPECT_EQ(api::describe(decode_json_scene("[1, 2]").errors.at(0)).rfind("(root): ", 0), 0u);
}

TEST(SceneJson, deep_nesting_is_refused_without_crashing) {
  const int depth = 100000;
  const std::string arrays = std::string(depth, '[') + std::string(depth, ']');
  SceneDecode d = decode_json_scene(arrays);
  EXPECT_TRUE(fails_at(d, "", "nested deeper"));
  std::string objects;
  for (int i = 0; i < depth; ++i) objects += "{\"a\":";
  objects += "1" + std::string(depth, '}');
  d = decode_json_scene(objects);
  EXPECT_TRUE(fails_at(d, "", "nested deeper"));
  // Unbalanced, too: refused before the parser sees it.
  EXPECT_TRUE(fails_at(decode_json_scene(std::string(depth, '[')), "", "nested deeper"));
  // Brackets inside strings are not nesting.
  json j = example();
  j["objects"][0]["material"] = std::string(1000, '[');
  EXPECT_TRUE(fails_at(decode(j), "/objects/0/material", "must be"));
}

TEST(SceneJson, custom_limits_are_over_limit) {
  DecodeOptions o;
  o.limits.max_width = 100;
  SceneDecode d = decode(example(), o);
  EXPECT_TRUE(fails_at(d, "/width", "exceeds the limit of 100"));
  EXPECT_TRUE(d.over_limit);

  o = {};
  o.limits.max_pixels = 640 * 480 - 1;
  d = decode(example(), o);
  EXPECT_TRUE(fails_at(d, "/width", "pixels"));
  EXPECT_TRUE(d.over_limit);

  o = {};
  o.limits.max_ray_depth = 4;
  d = decode(example(), o);
  EXPECT_TRUE(fails_at(d, "/ray_depth", "exceeds the limit of 4"));
  EXPECT_TRUE(d.over_limit);

  o = {};
  o.limits.max_objects = 2;
  d = decode(example(), o);
  EXPECT_TRUE(fails_at(d, "/objects", "limit"));
  EXPECT_TRUE(d.over_limit);

  o = {};
  o.limits.max_lights = 1;
  d = decode(example(), o);
  EXPECT_TRUE(fails_at(d, "/lights", "limit"));
  EXPECT_TRUE(d.over_limit);

  // At the limits exactly is fine.
  o = {};
  o.limits.max_width = 640;
  o.limits.max_height = 480;
  o.limits.max_pixels = 640 * 480;
  o.limits.max_ray_depth = 8;
  o.limits.max_objects = 3;
  o.limits.max_lights = 2;
  EXPECT_TRUE(decode(example(), o).ok()) << issues(decode(example(), o));

  // Default limits: a 100000 x 100000 image is over.
  json j = example();
  j["width"] = 100000;
  j["height"] = 100000;
  d = decode(j);
  EXPECT_TRUE(d.over_limit);
  EXPECT_FALSE(d.ok());
  j = example();
  j["ray_depth"] = 1000000000;
  EXPECT_TRUE(decode(j).over_limit);
}

}  // namespace
}  // namespace rt::test
