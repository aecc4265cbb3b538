// Triangles and meshes in both encodings (SCENE.md §5): TRIANGLE text with
// its zero-area rule, JSON triangle and mesh objects with errors at their
// pointers down to the index, the max_triangles limit, and round trips
// (text -> JSON -> scene, JSON mesh -> canonical JSON -> the same scene).

#include <charconv>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "api/codecs/scene_json.h"
#include "api/codecs/scene_text.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

using api::DecodeOptions;
using api::SceneDecode;
using api::decode_json_scene;
using api::decode_text_scene;
using nlohmann::json;

const char* const kTextHead =
    "DIMENSIONS 64 48\n"            // 1
    "SAMPLES 4\n"                   // 2
    "CAMERA_POSITION 0 2 0\n"       // 3
    "CAMERA_RIGHT 1 0 0\n"          // 4
    "CAMERA_UP 0 1 0\n"             // 5
    "CAMERA_FORWARD 0 0 -1\n"       // 6
    "CAMERA_FOV_X 1.54857776\n";    // 7

std::string issues(const std::vector<api::SceneIssue>& list) {
  std::string s;
  for (const auto& e : list) s += "  " + api::describe(e) + "\n";
  return s;
}

::testing::AssertionResult fails_at_line(const SceneDecode& d, int line, const std::string& reason) {
  if (d.ok()) return ::testing::AssertionFailure() << "decoded, expected an error on line " << line;
  for (const auto& e : d.errors) {
    if (e.line == line && e.message.find(reason) != std::string::npos) return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "no error on line " << line << " saying '" << reason << "':\n"
                                       << issues(d.errors);
}

::testing::AssertionResult fails_at(const SceneDecode& d, const std::string& pointer, const std::string& reason) {
  if (d.ok()) return ::testing::AssertionFailure() << "decoded, expected an error at " << pointer;
  for (const auto& e : d.errors) {
    if (e.pointer == pointer && e.message.find(reason) != std::string::npos) return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "no error at '" << pointer << "' saying '" << reason << "':\n"
                                       << issues(d.errors);
}

json json_head() {
  return {{"width", 64},
          {"height", 48},
          {"integrator", "path"},
          {"samples", 4},
          {"camera",
           {{"position", {0, 2, 0}}, {"right", {1, 0, 0}}, {"up", {0, 1, 0}}, {"forward", {0, 0, -1}},
            {"fov_x", 1.54857776}}}};
}

// A unit square of two triangles in the xz plane, with normals.
json square_mesh() {
  return {{"type", "mesh"},
          {"positions", {0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0, 1}},
          {"indices", {0, 2, 1, 0, 3, 2}},
          {"normals", {0, 1, 0, 0, 1, 0, 0, 1, 0, 0, 1, 0}},
          {"position", {0, 0, -3}},
          {"color", {0.5, 0.25, 1}}};
}

SceneDecode decode(const json& j, const DecodeOptions& o = {}) { return decode_json_scene(j.dump(), o); }

// -------------------------------------------------------------------- text

TEST(SceneTriangleText, triangle_with_the_usual_commands) {
  const std::string text = std::string(kTextHead) +
                           "NEW_PRIMITIVE\n"
                           "TRIANGLE 0 0 0 3 0 0 0 0 3\n"
                           "POSITION 0 0.5 -6\n"
                           "ROTATION 0 -0.3826834 0 0.9238795\n"
                           "COLOR 1 0.125 0.125\n"
                           "EMISSION 1 2 3\n"
                           "DIELECTRIC\n"
                           "IOR 1.25\n";
  const SceneDecode d = decode_text_scene(text);
  ASSERT_TRUE(d.ok()) << issues(d.errors);
  ASSERT_EQ(d.scene->objects.size(), 1u);
  const Object& o = d.scene->objects[0];
  EXPECT_EQ(o.shape, ShapeType::triangle);
  EXPECT_EQ(o.vertices[1], glm::vec3(3, 0, 0));
  EXPECT_EQ(o.vertices[2], glm::vec3(0, 0, 3));
  EXPECT_EQ(o.position, glm::vec3(0, 0.5f, -6));
  EXPECT_EQ(o.rotation, glm::quat(0.9238795f, 0, -0.3826834f, 0));
  EXPECT_EQ(o.color, glm::vec3(1, 0.125f, 0.125f));
  EXPECT_EQ(o.emission, glm::vec3(1, 2, 3));
  EXPECT_EQ(o.material, Material::dielectric);
  EXPECT_EQ(o.ior, 1.25f);
  EXPECT_EQ(d.scene->integrator, Integrator::path);
}

TEST(SceneTriangleText, arity_and_number_errors_name_the_line) {
  const std::string head = std::string(kTextHead) + "NEW_PRIMITIVE\n";  // line 8
  EXPECT_TRUE(fails_at_line(decode_text_scene(head + "TRIANGLE 0 0 0 1 0 0 0 0\n"), 9, "needs 9 arguments, got 8"));
  EXPECT_TRUE(fails_at_line(decode_text_scene(head + "TRIANGLE 0 0 0 1 0 0 0 x 1\n"), 9, "argument 8 'x' is not a number"));
  EXPECT_TRUE(fails_at_line(decode_text_scene(head + "TRIANGLE 0 0 0 1 0 0 0 1e39 1\n"), 9, "out of the range"));
  EXPECT_TRUE(fails_at_line(decode_text_scene(head + "TRIANGLE 0 0 0 1 0 0 0 nan 1\n"), 9, "NaN"));
  EXPECT_TRUE(fails_at_line(decode_text_scene(std::string(kTextHead) + "TRIANGLE 0 0 0 1 0 0 0 1 1\n"), 8,
                            "before any NEW_PRIMITIVE"));
  // Extra arguments: lenient skips them with a warning, strict refuses.
  const SceneDecode extra = decode_text_scene(head + "TRIANGLE 0 0 0 1 0 0 0 1 0 7\n");
  ASSERT_TRUE(extra.ok()) << issues(extra.errors);
  ASSERT_EQ(extra.warnings.size(), 1u);
  EXPECT_EQ(extra.warnings[0].line, 9);
  DecodeOptions strict;
  strict.strict = true;
  EXPECT_TRUE(fails_at_line(decode_text_scene(head + "TRIANGLE 0 0 0 1 0 0 0 1 0 7\n", strict), 9, "takes 9"));
}

TEST(SceneTriangleText, zero_area_is_dropped_leniently_and_refused_strictly) {
  const std::string text = std::string(kTextHead) +
                           "NEW_PRIMITIVE\n"                  // 8
                           "TRIANGLE 0 0 0 1 1 1 2 2 2\n"     // 9: on one line
                           "COLOR 1 0 0\n"                    // 10
                           "NEW_PRIMITIVE\n"                  // 11
                           "TRIANGLE 0 0 0 1 0 0 0 1 0\n"     // 12
                           "NEW_PRIMITIVE\n"                  // 13
                           "TRIANGLE 5 5 5 5 5 5 1 2 3\n";    // 14: two equal vertices
  const SceneDecode lenient = decode_text_scene(text);
  ASSERT_TRUE(lenient.ok()) << issues(lenient.errors);
  ASSERT_EQ(lenient.scene->objects.size(), 1u);
  EXPECT_EQ(lenient.scene->objects[0].vertices[1], glm::vec3(1, 0, 0));
  ASSERT_EQ(lenient.warnings.size(), 2u) << issues(lenient.warnings);
  EXPECT_EQ(lenient.warnings[0].line, 9);
  EXPECT_NE(lenient.warnings[0].message.find("zero area"), std::string::npos);
  EXPECT_EQ(lenient.warnings[1].line, 14);

  DecodeOptions strict;
  strict.strict = true;
  const SceneDecode refused = decode_text_scene(text, strict);
  EXPECT_TRUE(fails_at_line(refused, 9, "zero area"));
  EXPECT_TRUE(fails_at_line(refused, 14, "zero area"));
  EXPECT_EQ(refused.errors.size(), 2u) << issues(refused.errors);
}

TEST(SceneTriangleText, many_zero_area_triangles_give_bounded_warnings) {
  std::string text = kTextHead;
  for (int i = 0; i < 500; ++i) text += "NEW_PRIMITIVE\nTRIANGLE 0 0 0 1 1 1 2 2 2\n";
  text += "NEW_PRIMITIVE\nTRIANGLE 0 0 0 1 0 0 0 1 0\n";
  const SceneDecode d = decode_text_scene(text);
  ASSERT_TRUE(d.ok()) << issues(d.errors);
  EXPECT_EQ(d.scene->objects.size(), 1u);
  ASSERT_EQ(d.warnings.size(), 21u);
  EXPECT_NE(d.warnings.back().message.find("480 more zero-area"), std::string::npos) << d.warnings.back().message;
  EXPECT_EQ(d.warnings.back().line, 8 + 2 * 20 + 1);
}

TEST(SceneTriangleText, triangles_count_against_max_triangles_not_max_objects) {
  std::string text = std::string(kTextHead) + "NEW_PRIMITIVE\nBOX 1 1 1\n";  // lines 8, 9
  for (int i = 0; i < 3; ++i) text += "NEW_PRIMITIVE\nTRIANGLE 0 0 0 1 0 0 0 1 0\n";  // 10.., 12.., 14..
  DecodeOptions o;
  o.limits.max_objects = 1;
  o.limits.max_triangles = 3;
  const SceneDecode at = decode_text_scene(text, o);
  ASSERT_TRUE(at.ok()) << issues(at.errors);
  EXPECT_EQ(at.scene->objects.size(), 4u);
  o.limits.max_triangles = 2;
  const SceneDecode over = decode_text_scene(text, o);
  EXPECT_TRUE(fails_at_line(over, 14, "more than 2 triangles (the limit)"));
  EXPECT_TRUE(over.over_limit);
  o.limits.max_triangles = 3;
  const SceneDecode boxes = decode_text_scene(text + "NEW_PRIMITIVE\nBOX 1 1 1\n", o);  // line 16
  EXPECT_TRUE(fails_at_line(boxes, 16, "more than 1 primitives (the limit)"));
  EXPECT_TRUE(boxes.over_limit);
}

TEST(SceneTriangleText, course_practice5_scenes_decode) {
  for (const char* name : {"practice5_1", "practice5_2", "practice5_dragon_10k"}) {
    const auto text = read_file(course_dir() / (std::string(name) + ".txt"));
    ASSERT_TRUE(text) << name;
    DecodeOptions strict;
    strict.strict = true;
    const SceneDecode d = decode_text_scene(*text, strict);
    ASSERT_TRUE(d.ok()) << name << "\n" << issues(d.errors);
    EXPECT_EQ(d.scene->integrator, Integrator::path) << name;
    std::size_t triangles = 0;
    for (const Object& o : d.scene->objects) triangles += o.shape == ShapeType::triangle;
    EXPECT_EQ(triangles, std::string(name) == "practice5_dragon_10k" ? 9992u : 1u) << name;
  }
  const auto s = load_course_scene("practice5_2");
  ASSERT_TRUE(s);
  EXPECT_EQ(s->objects[1].shape, ShapeType::triangle);
  EXPECT_EQ(s->objects[1].vertices[1], glm::vec3(2, 3.464f, 0));
  EXPECT_EQ(s->objects[1].emission, glm::vec3(1, 0.5f, 0.25f));
  EXPECT_EQ(s->objects[1].color, glm::vec3(0));
}

// A course-style scene of `n` TRIANGLE primitives, as the course's 100k
// dragons are written (NEW_PRIMITIVE, TRIANGLE, POSITION, COLOR): about 133
// bytes a triangle. Deterministic (an LCG), numbers with 6 digits.
std::string many_triangles(int n) {
  std::string t = kTextHead;
  t.reserve(t.size() + static_cast<std::size_t>(n) * 140);
  std::uint32_t state = 1;
  char buf[32];
  for (int i = 0; i < n; ++i) {
    t += "NEW_PRIMITIVE\nTRIANGLE";
    for (int k = 0; k < 9; ++k) {
      state = state * 1664525u + 1013904223u;
      const double v = (state >> 8) * (8.0 / 16777216.0) - 4.0;
      const auto r = std::to_chars(buf, buf + sizeof buf, v, std::chars_format::general, 6);
      t += ' ';
      t.append(buf, r.ptr);
    }
    t += " \nPOSITION 0 0 0\nCOLOR 0.5 0.5 1\n";
  }
  return t;
}

TEST(SceneTriangleText, two_hundred_thousand_triangles_load_within_the_default_limits) {
  const std::string text = many_triangles(200000);
  EXPECT_GT(text.size(), 25u << 20);
  EXPECT_LT(text.size(), 64u << 20);  // the server's default body limit (api/http/http_api.h)
  const auto t0 = std::chrono::steady_clock::now();
  const SceneDecode d = decode_text_scene(text);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(d.ok()) << issues(d.errors);
  EXPECT_EQ(d.scene->objects.size(), 200000u);
  std::printf("200k TRIANGLE primitives, %zu bytes: decoded in %.0f ms (wall)\n", text.size(), ms);
  // Generous (sanitizer builds, a busy machine): about 0.2 s of CPU in a release build.
  EXPECT_LT(ms, 20000.0);
}

// -------------------------------------------------------------------- JSON

TEST(SceneMeshJson, triangle_object) {
  json j = json_head();
  j["objects"] = {{{"type", "triangle"},
                   {"vertices", {{0, 0, 0}, {3, 0, 0}, {0, 0, 3}}},
                   {"position", {0, 0.5, -6}},
                   {"emission", {1, 1, 1}},
                   {"material", "metallic"}}};
  const SceneDecode d = decode(j);
  ASSERT_TRUE(d.ok()) << issues(d.errors);
  const Object& o = d.scene->objects.at(0);
  EXPECT_EQ(o.shape, ShapeType::triangle);
  EXPECT_EQ(o.vertices[2], glm::vec3(0, 0, 3));
  EXPECT_EQ(o.material, Material::metallic);

  j["objects"][0]["vertices"][2] = {6, 0, 0};
  EXPECT_TRUE(fails_at(decode(j), "/objects/0/vertices", "zero area"));
  j["objects"][0]["vertices"] = {{0, 0, 0}, {3, 0, 0}};
  EXPECT_TRUE(fails_at(decode(j), "/objects/0/vertices", "array of 3 vertices"));
  j["objects"][0]["vertices"] = {{0, 0, 0}, {3, 0, 0}, {0, "x", 0}};
  EXPECT_TRUE(fails_at(decode(j), "/objects/0/vertices/2/1", "must be a number"));
  j["objects"][0].erase("vertices");
  EXPECT_TRUE(fails_at(decode(j), "/objects/0/vertices", "is required"));
  j["objects"][0]["vertices"] = {{0, 0, 0}, {3, 0, 0}, {0, 0, 3}};
  j["objects"][0]["radii"] = {1, 1, 1};
  EXPECT_TRUE(fails_at(decode(j), "/objects/0/radii", "unknown key"));
}

TEST(SceneMeshJson, mesh_object_decodes_into_its_own_mesh) {
  json j = json_head();
  json second = square_mesh();
  second["linear"] = {2, 0, 0, 0, 1, 0, 0, 0.5, 3};  // row-major
  second.erase("normals");
  j["objects"] = {square_mesh(), {{"type", "box"}, {"half_size", {1, 1, 1}}}, second};
  const SceneDecode d = decode(j);
  ASSERT_TRUE(d.ok()) << issues(d.errors);
  const Scene& s = *d.scene;
  ASSERT_EQ(s.objects.size(), 3u);
  ASSERT_EQ(s.meshes.size(), 2u);
  EXPECT_EQ(s.objects[0].shape, ShapeType::mesh);
  EXPECT_EQ(s.objects[0].mesh, 0u);
  EXPECT_EQ(s.objects[2].mesh, 1u);
  const Mesh& m = *s.meshes[0];
  ASSERT_EQ(m.positions.size(), 4u);
  EXPECT_EQ(m.positions[2], glm::vec3(1, 0, 1));
  EXPECT_EQ(m.indices, (std::vector<std::uint32_t>{0, 2, 1, 0, 3, 2}));
  ASSERT_EQ(m.normals.size(), 4u);
  EXPECT_EQ(m.normals[3], glm::vec3(0, 1, 0));
  EXPECT_TRUE(s.meshes[1]->normals.empty());
  EXPECT_EQ(s.objects[0].linear, glm::mat3(1.0f));
  // glm is column-major: linear[column][row]; the JSON row 3 is (0, 0.5, 3).
  EXPECT_EQ(s.objects[2].linear[0][0], 2.0f);
  EXPECT_EQ(s.objects[2].linear[1][2], 0.5f);
  EXPECT_EQ(s.objects[2].linear[2][2], 3.0f);
  EXPECT_EQ(s.objects[2].linear[2][1], 0.0f);
  EXPECT_EQ(s.objects[0].color, glm::vec3(0.5f, 0.25f, 1));
}

TEST(SceneMeshJson, mesh_errors_name_their_pointer_down_to_the_index) {
  const auto with = [](const char* key, json value) {
    json j = json_head();
    json m = square_mesh();
    if (value.is_null()) m.erase(key);
    else m[key] = std::move(value);
    j["objects"] = {{{"type", "box"}, {"half_size", {1, 1, 1}}}, m};
    return decode(j);
  };
  EXPECT_TRUE(fails_at(with("indices", {0, 2, 1, 0, 3, 17}), "/objects/1/indices/5", "index 17 is out of range"));
  EXPECT_TRUE(fails_at(with("indices", {0, 2, 1, 0, 3}), "/objects/1/indices", "not a multiple of 3"));
  EXPECT_TRUE(fails_at(with("indices", {0, 2, -1}), "/objects/1/indices/2", "at least 0"));
  EXPECT_TRUE(fails_at(with("indices", {0, 2, 1.5}), "/objects/1/indices/2", "whole number"));
  EXPECT_TRUE(fails_at(with("indices", {0, 2, 4294967296.0}), "/objects/1/indices/2", "largest index"));
  EXPECT_TRUE(fails_at(with("indices", {0, "2", 1}), "/objects/1/indices/1", "must be a number"));
  EXPECT_TRUE(fails_at(with("indices", json::array()), "/objects/1/indices", "must not be empty"));
  EXPECT_TRUE(fails_at(with("indices", nullptr), "/objects/1/indices", "is required"));
  EXPECT_TRUE(fails_at(with("indices", 5), "/objects/1/indices", "must be an array of numbers"));
  EXPECT_TRUE(fails_at(with("positions", {0, 0, 0, 1, 0, 0, 1, 0, 1, 0, 0}), "/objects/1/positions",
                       "not a multiple of 3"));
  EXPECT_TRUE(fails_at(with("positions", {0, 0, 0, 1, 0, 0, 1, {0}, 1, 0, 0, 1}), "/objects/1/positions/7",
                       "not an array"));
  EXPECT_TRUE(fails_at(with("positions", json::array()), "/objects/1/positions", "must not be empty"));
  EXPECT_TRUE(fails_at(with("normals", {0, 1, 0}), "/objects/1/normals", "one normal"));
  EXPECT_TRUE(fails_at(with("normals", {0, 1, 0, 0, 1, 0, 0, 0, 0, 0, 1, 0}), "/objects/1/normals/6",
                       "vertex 2 is a zero-length vector"));
  EXPECT_TRUE(fails_at(with("linear", {1, 0, 0, 0, 1, 0, 0, 0}), "/objects/1/linear", "9 numbers"));
  EXPECT_TRUE(fails_at(with("linear", {1, 0, 0, 0, 1, 0, 0, 2, 0}), "/objects/1/linear", "invertible"));
  EXPECT_TRUE(fails_at(with("mesh", 0), "/objects/1/positions", "not both"));
  EXPECT_TRUE(fails_at(with("vertices", {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}), "/objects/1/vertices", "unknown key"));
  // Non-finite and out-of-float-range numbers: JSON has no NaN, but 1e39 is
  // past a float and 1e400 past a double.
  json j = json_head();
  j["objects"] = {square_mesh()};
  std::string text = j.dump();
  const std::string big = text;
  text.replace(text.find("\"positions\":[0,"), 15, "\"positions\":[1e39,");
  EXPECT_TRUE(fails_at(decode_json_scene(text), "/objects/0/positions/0", "out of the range of a 32-bit float"));
  std::string huge = big;
  huge.replace(huge.find("\"positions\":[0,"), 15, "\"positions\":[1e400,");
  EXPECT_TRUE(fails_at(decode_json_scene(huge), "/objects/0/positions/0", "number overflow"));
}

TEST(SceneMeshJson, shared_meshes_are_placed_by_reference) {
  json j = json_head();
  json mesh = square_mesh();
  j["meshes"] = {{{"positions", mesh["positions"]}, {"indices", mesh["indices"]}}};
  j["objects"] = {{{"type", "mesh"}, {"mesh", 0}, {"position", {1, 0, 0}}},
                  square_mesh(),
                  {{"type", "mesh"}, {"mesh", 0}, {"position", {-1, 0, 0}}}};
  const SceneDecode d = decode(j);
  ASSERT_TRUE(d.ok()) << issues(d.errors);
  const Scene& s = *d.scene;
  ASSERT_EQ(s.meshes.size(), 2u);
  EXPECT_EQ(s.objects[0].mesh, 0u);
  EXPECT_EQ(s.objects[1].mesh, 1u);  // its own, after "meshes"
  EXPECT_EQ(s.objects[2].mesh, 0u);
  EXPECT_EQ(s.meshes[0], s.meshes.at(s.objects[2].mesh));

  j["objects"][2]["mesh"] = 1;
  EXPECT_TRUE(fails_at(decode(j), "/objects/2/mesh", "refers to mesh 1, but \"meshes\" has 1"));
  j["objects"][2]["mesh"] = -1;
  EXPECT_TRUE(fails_at(decode(j), "/objects/2/mesh", "at least 0"));
  j["objects"][2]["mesh"] = 0;
  j["meshes"][0]["indices"] = {0, 1, 9};
  EXPECT_TRUE(fails_at(decode(j), "/meshes/0/indices/2", "out of range"));
  j["meshes"][0]["indices"] = {0, 1, 2};
  j["meshes"][0]["color"] = {1, 1, 1};
  EXPECT_TRUE(fails_at(decode(j), "/meshes/0/color", "unknown key"));
}

TEST(SceneMeshJson, triangles_count_once_per_placement_against_max_triangles) {
  json j = json_head();
  json mesh = square_mesh();  // 2 triangles
  j["meshes"] = {{{"positions", mesh["positions"]}, {"indices", mesh["indices"]}}};
  j["objects"] = {{{"type", "mesh"}, {"mesh", 0}},
                  {{"type", "mesh"}, {"mesh", 0}},
                  {{"type", "triangle"}, {"vertices", {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}}},
                  square_mesh()};
  DecodeOptions o;
  o.limits.max_objects = 3;  // the three mesh objects; the triangle is not one
  o.limits.max_triangles = 7;
  const SceneDecode at = decode(j, o);
  ASSERT_TRUE(at.ok()) << issues(at.errors);
  o.limits.max_triangles = 6;  // 4 stored, 7 placed: the second placement of "meshes"/0 is one too many
  const SceneDecode over = decode(j, o);
  EXPECT_TRUE(fails_at(over, "/objects/1/mesh", "more than 6 triangles"));
  EXPECT_TRUE(over.over_limit);
  o.limits.max_triangles = 7;
  o.limits.max_objects = 2;
  const SceneDecode objects = decode(j, o);
  EXPECT_TRUE(fails_at(objects, "/objects", "more than 2 objects"));
  EXPECT_TRUE(objects.over_limit);
  // Triangle objects are refused as they stream by.
  json tris = json_head();
  for (int i = 0; i < 3; ++i) tris["objects"].push_back({{"type", "triangle"}, {"vertices", {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}}}});
  o = {};
  o.limits.max_triangles = 2;
  const SceneDecode early = decode(tris, o);
  EXPECT_TRUE(fails_at(early, "/objects", "more than 2 triangles"));
  EXPECT_TRUE(early.over_limit);
  // Numbers past what max_triangles allows are refused as they stream by.
  o = {};
  o.limits.max_triangles = 1;
  json big = json_head();
  big["objects"] = {square_mesh()};
  const SceneDecode numbers = decode(big, o);
  EXPECT_TRUE(fails_at(numbers, "/objects/0/indices/3", "more than 3 indices"));
  EXPECT_TRUE(numbers.over_limit);
}

// ------------------------------------------------------------- round trips

void expect_same_scene(const Scene& a, const Scene& b) {
  ASSERT_EQ(a.objects.size(), b.objects.size());
  ASSERT_EQ(a.meshes.size(), b.meshes.size());
  for (std::size_t i = 0; i < a.objects.size(); ++i) {
    const Object &x = a.objects[i], &y = b.objects[i];
    EXPECT_EQ(x.shape, y.shape) << i;
    EXPECT_EQ(x.vertices, y.vertices) << i;
    EXPECT_EQ(x.mesh, y.mesh) << i;
    EXPECT_EQ(x.linear, y.linear) << i;
    EXPECT_EQ(x.position, y.position) << i;
    EXPECT_EQ(x.rotation, y.rotation) << i;
    EXPECT_EQ(x.color, y.color) << i;
    EXPECT_EQ(x.emission, y.emission) << i;
    EXPECT_EQ(x.material, y.material) << i;
    EXPECT_EQ(x.ior, y.ior) << i;
    if (x.shape != ShapeType::triangle && x.shape != ShapeType::mesh) {
      EXPECT_EQ(x.size, y.size) << i;
    }
  }
  for (std::size_t i = 0; i < a.meshes.size(); ++i) {
    EXPECT_EQ(a.meshes[i]->positions, b.meshes[i]->positions) << i;
    EXPECT_EQ(a.meshes[i]->indices, b.meshes[i]->indices) << i;
    EXPECT_EQ(a.meshes[i]->normals, b.meshes[i]->normals) << i;
  }
  // Shared stays shared.
  for (std::size_t i = 0; i < a.objects.size(); ++i) {
    for (std::size_t k = 0; k < i; ++k) {
      if (a.objects[i].shape == ShapeType::mesh && a.objects[k].shape == ShapeType::mesh) {
        EXPECT_EQ(a.objects[i].mesh == a.objects[k].mesh, b.objects[i].mesh == b.objects[k].mesh);
      }
    }
  }
}

TEST(SceneMeshRoundTrip, text_to_json_to_scene) {
  const auto text = read_file(course_dir() / "practice5_dragon_10k.txt");
  ASSERT_TRUE(text);
  const SceneDecode d = decode_text_scene(*text);
  ASSERT_TRUE(d.ok());
  const std::string js = api::encode_json_scene(*d.scene).dump();
  const SceneDecode back = decode_json_scene(js);
  ASSERT_TRUE(back.ok()) << issues(back.errors);
  expect_same_scene(*d.scene, *back.scene);
  EXPECT_EQ(api::encode_json_scene(*back.scene).dump(), js);
  // And the text encoder writes TRIANGLE back.
  const SceneDecode again = decode_text_scene(api::encode_text_scene(*back.scene));
  ASSERT_TRUE(again.ok()) << issues(again.errors);
  expect_same_scene(*d.scene, *again.scene);
}

TEST(SceneMeshRoundTrip, json_mesh_scene_is_a_fixed_point_with_exact_floats) {
  json j = json_head();
  json m = square_mesh();
  // Floats that need all their digits, and the smallest and largest.
  m["positions"] = {0.1, 1.0 / 3.0, 3.4028234663852886e38, 1e-45, -2.5, 7, 1, 0, 1, 0, 0, 1};
  m["linear"] = {0.3, 0, 0, 0, 1.0 / 7.0, 0, 0.25, 0, 1};
  m["rotation"] = {0.31246, 0.15623, 0.15623, 0.92388};
  j["objects"] = {m, {{"type", "triangle"}, {"vertices", {{0.1, 0.2, 0.3}, {1, 0, 0}, {0, 1, 0}}}}};
  const SceneDecode d = decode(j);
  ASSERT_TRUE(d.ok()) << issues(d.errors);
  const json canonical = api::encode_json_scene(*d.scene);
  EXPECT_FALSE(canonical.contains("meshes"));  // one placement each: written inside its object
  const SceneDecode back = decode_json_scene(canonical.dump());
  ASSERT_TRUE(back.ok()) << issues(back.errors);
  expect_same_scene(*d.scene, *back.scene);
  EXPECT_EQ(api::encode_json_scene(*back.scene), canonical);
}

TEST(SceneMeshRoundTrip, text_and_its_json_render_the_same_bytes) {
  for (const char* name : {"practice5_1", "practice5_2"}) {
    const auto s = load_course_scene(name);
    ASSERT_TRUE(s) << name;
    const SceneDecode back = decode_json_scene(api::encode_json_scene(*s).dump());
    ASSERT_TRUE(back.ok()) << issues(back.errors);
    Scene a = *s, b = *back.scene;
    for (Scene* x : {&a, &b}) {
      x->width = 48;
      x->height = 36;
      x->samples = 2;
    }
    const Image8 ia = render_8bit(a, 1), ib = render_8bit(b, 2);
    EXPECT_EQ(ia.rgb, ib.rgb) << name;
    std::size_t lit = 0;
    for (const auto v : ia.rgb) lit += v > 0;
    EXPECT_GT(lit, ia.rgb.size() / 4) << name;  // not a black image
  }
}

TEST(SceneMeshRoundTrip, a_mesh_placed_twice_is_written_once) {
  // As a glTF mesh used by two nodes decodes: one Scene::meshes entry, two objects.
  Scene s;
  s.width = 8;
  s.height = 8;
  auto mesh = std::make_shared<Mesh>();
  mesh->positions = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  mesh->indices = {0, 1, 2};
  mesh->normals = {{0, 0, 1}, {0, 0, 1}, {0, 0.1f, 1}};
  s.meshes.push_back(mesh);
  Object a;
  a.shape = ShapeType::mesh;
  a.mesh = 0;
  a.linear = glm::mat3(2.0f);
  a.linear[1][0] = 0.5f;  // shear
  Object b = a;
  b.linear = glm::mat3(1.0f);
  b.position = {3, 0, 0};
  s.objects = {a, b};
  const json canonical = api::encode_json_scene(s);
  ASSERT_TRUE(canonical.contains("meshes"));
  EXPECT_EQ(canonical["meshes"].size(), 1u);
  EXPECT_EQ(canonical["objects"][1]["mesh"], 0);
  const SceneDecode back = decode_json_scene(canonical.dump());
  ASSERT_TRUE(back.ok()) << issues(back.errors);
  expect_same_scene(s, *back.scene);
  EXPECT_EQ(api::encode_json_scene(*back.scene), canonical);
}

}  // namespace
}  // namespace rt::test
