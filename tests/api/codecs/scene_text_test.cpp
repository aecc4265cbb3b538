// The course text format (SCENE.md §3): what it accepts, and that every
// error names its line and reason.

#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "api/codecs/scene_text.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

using api::DecodeOptions;
using api::SceneDecode;
using api::decode_text_scene;

// A valid whitted scene; tests replace or insert lines by number.
const std::vector<std::string> kBase = {
    "DIMENSIONS 64 48",              // 1
    "BG_COLOR 0 0 0.5",              // 2
    "RAY_DEPTH 4",                   // 3
    "AMBIENT_LIGHT 0.1 0.2 0.3",     // 4
    "CAMERA_POSITION 0 1.5 0",       // 5
    "CAMERA_RIGHT 1 0 0",            // 6
    "CAMERA_UP 0 1 0",               // 7
    "CAMERA_FORWARD 0 0 -1",         // 8
    "CAMERA_FOV_X 1.5708",           // 9
    "NEW_LIGHT",                     // 10
    "LIGHT_DIRECTION 0 1 0",         // 11
    "LIGHT_INTENSITY 1 1 1",         // 12
    "NEW_PRIMITIVE",                 // 13
    "ELLIPSOID 1 2 3",               // 14
    "POSITION 0 0 -5",               // 15
    "COLOR 1 0 0",                   // 16
};

std::string join(const std::vector<std::string>& lines, const char* eol = "\n") {
  std::string s;
  for (const auto& l : lines) s += l + eol;
  return s;
}

// kBase with line `n` (1-based) replaced.
std::string with_line(int n, const std::string& text) {
  auto lines = kBase;
  lines.at(static_cast<std::size_t>(n - 1)) = text;
  return join(lines);
}

// kBase with `text` inserted so that it becomes line `n`.
std::string with_inserted(int n, const std::string& text) {
  auto lines = kBase;
  lines.insert(lines.begin() + (n - 1), text);
  return join(lines);
}

std::string issues(const std::vector<api::SceneIssue>& v) {
  std::string s;
  for (const auto& i : v) s += "  " + api::describe(i) + "\n";
  return s;
}

// The decode failed, and some error is on `line` and says `reason`.
::testing::AssertionResult fails_at(const SceneDecode& d, int line, const std::string& reason) {
  if (d.ok()) return ::testing::AssertionFailure() << "decoded, expected an error on line " << line;
  for (const auto& e : d.errors) {
    if (e.line == line && e.message.find(reason) != std::string::npos) return ::testing::AssertionSuccess();
  }
  return ::testing::AssertionFailure() << "no error on line " << line << " saying '" << reason << "'; errors:\n"
                                       << issues(d.errors);
}

TEST(SceneText, base_scene_decodes_every_field) {
  const SceneDecode d = decode_text_scene(join(kBase));
  ASSERT_TRUE(d.ok()) << issues(d.errors);
  EXPECT_TRUE(d.warnings.empty()) << issues(d.warnings);
  const Scene& s = *d.scene;
  EXPECT_EQ(s.width, 64);
  EXPECT_EQ(s.height, 48);
  expect_vec3_eq(s.background, {0.0f, 0.0f, 0.5f}, "background");
  EXPECT_EQ(s.ray_depth, 4);
  expect_vec3_eq(s.ambient, {0.1f, 0.2f, 0.3f}, "ambient");
  expect_vec3_eq(s.camera.position, {0.0f, 1.5f, 0.0f}, "camera.position");
  expect_vec3_eq(s.camera.forward, {0.0f, 0.0f, -1.0f}, "camera.forward");
  EXPECT_EQ(s.camera.fov_x, 1.5708f);
  EXPECT_EQ(s.integrator, Integrator::whitted);
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_EQ(s.lights[0].type, LightType::directional);
  expect_vec3_eq(s.lights[0].direction, {0.0f, 1.0f, 0.0f}, "light direction");
  ASSERT_EQ(s.objects.size(), 1u);
  const Object& o = s.objects[0];
  EXPECT_EQ(o.shape, ShapeType::ellipsoid);
  expect_vec3_eq(o.size, {1.0f, 2.0f, 3.0f}, "radii");
  expect_vec3_eq(o.position, {0.0f, 0.0f, -5.0f}, "position");
  expect_vec3_eq(o.color, {1.0f, 0.0f, 0.0f}, "color");
  EXPECT_EQ(o.material, Material::diffuse);
  EXPECT_EQ(o.rotation, glm::quat(1.0f, 0.0f, 0.0f, 0.0f));
}

TEST(SceneText, materials_rotation_and_point_lights) {
  auto lines = kBase;
  lines.insert(lines.end(), {"ROTATION 0.31246 0.15623 0.15623 0.92388", "DIELECTRIC", "IOR 1.04", "NEW_PRIMITIVE",
                             "BOX 0.5 0.5 2.5", "METALLIC", "NEW_PRIMITIVE", "PLANE 0 1 0", "NEW_LIGHT",
                             "LIGHT_POSITION -1 0.5 -2", "LIGHT_ATTENUATION 1 0 0.1", "LIGHT_INTENSITY 0.125 2 0.125"});
  const SceneDecode d = decode_text_scene(join(lines));
  ASSERT_TRUE(d.ok()) << issues(d.errors);
  const Scene& s = *d.scene;
  ASSERT_EQ(s.objects.size(), 3u);
  // ROTATION is x y z w; glm::quat stores w first.
  EXPECT_EQ(s.objects[0].rotation.x, 0.31246f);
  EXPECT_EQ(s.objects[0].rotation.w, 0.92388f);
  EXPECT_EQ(s.objects[0].material, Material::dielectric);
  EXPECT_EQ(s.objects[0].ior, 1.04f);
  EXPECT_EQ(s.objects[1].shape, ShapeType::box);
  EXPECT_EQ(s.objects[1].material, Material::metallic);
  EXPECT_EQ(s.objects[2].shape, ShapeType::plane);
  ASSERT_EQ(s.lights.size(), 2u);
  EXPECT_EQ(s.lights[1].type, LightType::point);
  expect_vec3_eq(s.lights[1].position, {-1.0f, 0.5f, -2.0f}, "light position");
  expect_vec3_eq(s.lights[1].attenuation, {1.0f, 0.0f, 0.1f}, "attenuation");
}

TEST(SceneText, integrator_is_flat_without_lighting_commands) {
  std::vector<std::string> lines;
  for (const auto& l : kBase) {
    if (l.rfind("RAY_DEPTH", 0) != 0 && l.rfind("AMBIENT", 0) != 0 && l.rfind("NEW_LIGHT", 0) != 0 &&
        l.rfind("LIGHT_", 0) != 0) {
      lines.push_back(l);
    }
  }
  const SceneDecode d = decode_text_scene(join(lines));
  ASSERT_TRUE(d.ok()) << issues(d.errors);
  EXPECT_EQ(d.scene->integrator, Integrator::flat);
  // Any one of them makes it whitted.
  for (const char* hint : {"RAY_DEPTH 3", "AMBIENT_LIGHT 0 0 0"}) {
    auto more = lines;
    more.push_back(hint);
    const SceneDecode w = decode_text_scene(join(more));
    ASSERT_TRUE(w.ok()) << issues(w.errors);
    EXPECT_EQ(w.scene->integrator, Integrator::whitted) << hint;
  }
}

TEST(SceneText, crlf_tabs_and_blank_lines_are_whitespace) {
  std::string text = "\n\n";
  for (const auto& l : kBase) text += "  " + l + " \t\r\n\r\n";
  const SceneDecode crlf = decode_text_scene(text);
  const SceneDecode lf = decode_text_scene(join(kBase));
  ASSERT_TRUE(crlf.ok()) << issues(crlf.errors);
  ASSERT_TRUE(lf.ok());
  EXPECT_TRUE(crlf.warnings.empty()) << issues(crlf.warnings);
  expect_scenes_equal(*crlf.scene, *lf.scene);
  // Scientific notation and an explicit plus sign are numbers.
  const SceneDecode sci = decode_text_scene(with_line(15, "POSITION -7.45058e-09 +1E2 -5"));
  ASSERT_TRUE(sci.ok()) << issues(sci.errors);
  expect_vec3_eq(sci.scene->objects[0].position, {-7.45058e-09f, 100.0f, -5.0f}, "position");
}

TEST(SceneText, non_number_argument_names_line_and_argument) {
  const SceneDecode d = decode_text_scene(with_line(15, "POSITION 0 x -5"));
  EXPECT_TRUE(fails_at(d, 15, "POSITION argument 2 'x' is not a number"));
  EXPECT_FALSE(d.over_limit);
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(16, "COLOR 1 0 0.5.5")), 16, "is not a number"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(16, "COLOR 1 0 1,5")), 16, "is not a number"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(1, "DIMENSIONS 64px 48")), 1, "is not a number"));
}

TEST(SceneText, nan_and_infinity_are_errors) {
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(15, "POSITION nan 0 -5")), 15, "is NaN"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(15, "POSITION 0 NaN -5")), 15, "is NaN"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(16, "COLOR inf 0 0")), 16, "is infinite"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(16, "COLOR 0 -infinity 0")), 16, "is infinite"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(9, "CAMERA_FOV_X nan")), 9, "is NaN"));
}

TEST(SceneText, numbers_beyond_float_range_are_errors) {
  // 1e400 overflows even a double; 1e39 is a double but no float.
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(16, "COLOR 1e400 0 0")), 16, "'1e400' is out of range"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(15, "POSITION 0 -1e400 0")), 15, "out of range"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(15, "POSITION 0 0 1e39")), 15,
                       "out of the range of a 32-bit float"));
}

TEST(SceneText, zero_length_directions_are_errors) {
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(8, "CAMERA_FORWARD 0 0 0")), 8,
                       "CAMERA_FORWARD must not be a zero-length vector"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(6, "CAMERA_RIGHT 0 0 0")), 6, "zero-length"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(7, "CAMERA_UP 0 -0 0")), 7, "zero-length"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(11, "LIGHT_DIRECTION 0 0 0")), 11,
                       "LIGHT_DIRECTION must not be a zero-length vector"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(14, "PLANE 0 0 0")), 14, "PLANE must not be a zero-length vector"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_inserted(17, "ROTATION 0 0 0 0")), 17, "zero quaternion"));
}

TEST(SceneText, non_positive_sizes_are_errors) {
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(14, "ELLIPSOID -1 1 1")), 14,
                       "ELLIPSOID sizes must all be greater than 0"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(14, "BOX 1 0 1")), 14, "BOX sizes must all be greater than 0"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_inserted(17, "IOR 0")), 17, "IOR must be greater than 0"));
  // A plane's "size" is its normal: any non-zero direction, negative parts included.
  EXPECT_TRUE(decode_text_scene(with_line(14, "PLANE 0 -1 0")).ok());
}

TEST(SceneText, too_few_arguments_are_errors) {
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(16, "COLOR 1 1")), 16, "COLOR needs 3 arguments, got 2"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(1, "DIMENSIONS 64")), 1, "DIMENSIONS needs 2 arguments, got 1"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(9, "CAMERA_FOV_X")), 9, "needs 1 argument, got 0"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_inserted(17, "ROTATION 0 0 1")), 17, "needs 4 arguments, got 3"));
}

TEST(SceneText, bad_values_of_counts_and_angles) {
  const SceneDecode zero = decode_text_scene(with_line(1, "DIMENSIONS 0 48"));
  EXPECT_TRUE(fails_at(zero, 1, "must be at least 1"));
  EXPECT_FALSE(zero.over_limit);
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(1, "DIMENSIONS 64.5 48")), 1, "whole number"));
  const SceneDecode depth = decode_text_scene(with_line(3, "RAY_DEPTH 0"));
  EXPECT_TRUE(fails_at(depth, 3, "RAY_DEPTH must be at least 1"));
  EXPECT_FALSE(depth.over_limit);
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(9, "CAMERA_FOV_X 3.2")), 9, "between 0 and pi"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(9, "CAMERA_FOV_X 0")), 9, "between 0 and pi"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_inserted(13, "LIGHT_ATTENUATION 0 0 0")), 13,
                       "LIGHT_ATTENUATION must be non-negative and not all zero"));
}

TEST(SceneText, huge_dimensions_are_over_the_limit) {
  const SceneDecode d = decode_text_scene(with_line(1, "DIMENSIONS 100000 100000"));
  EXPECT_TRUE(fails_at(d, 1, "exceeds the limit"));
  EXPECT_TRUE(d.over_limit);
  // Each side within its limit, the product not.
  const SceneDecode area = decode_text_scene(with_line(1, "DIMENSIONS 16384 16384"));
  EXPECT_TRUE(fails_at(area, 1, "pixels"));
  EXPECT_TRUE(area.over_limit);
}

TEST(SceneText, huge_ray_depth_is_over_the_limit) {
  const SceneDecode d = decode_text_scene(with_line(3, "RAY_DEPTH 1000000000"));
  EXPECT_TRUE(fails_at(d, 3, "RAY_DEPTH exceeds the limit"));
  EXPECT_TRUE(d.over_limit);
}

TEST(SceneText, custom_limits_apply) {
  DecodeOptions o;
  o.limits.max_width = 32;
  EXPECT_TRUE(decode_text_scene(join(kBase), o).over_limit);

  o = {};
  o.limits.max_pixels = 64 * 48 - 1;
  EXPECT_TRUE(decode_text_scene(join(kBase), o).over_limit);

  o = {};
  o.limits.max_ray_depth = 3;
  const SceneDecode depth = decode_text_scene(join(kBase), o);
  EXPECT_TRUE(fails_at(depth, 3, "exceeds the limit of 3"));
  EXPECT_TRUE(depth.over_limit);

  o = {};
  o.limits.max_objects = 1;
  const SceneDecode objects = decode_text_scene(with_inserted(17, "NEW_PRIMITIVE"), o);
  EXPECT_TRUE(fails_at(objects, 17, "the limit"));
  EXPECT_TRUE(objects.over_limit);

  o = {};
  o.limits.max_lights = 1;
  const SceneDecode lights = decode_text_scene(with_inserted(13, "NEW_LIGHT"), o);
  EXPECT_TRUE(fails_at(lights, 13, "the limit"));
  EXPECT_TRUE(lights.over_limit);

  // At the limit is fine.
  o = {};
  o.limits.max_width = 64;
  o.limits.max_height = 48;
  o.limits.max_pixels = 64 * 48;
  o.limits.max_ray_depth = 4;
  o.limits.max_objects = 1;
  o.limits.max_lights = 1;
  EXPECT_TRUE(decode_text_scene(join(kBase), o).ok());
}

TEST(SceneText, object_commands_before_new_primitive_are_errors) {
  for (const char* cmd : {"POSITION 1 2 3", "COLOR 1 1 1", "ELLIPSOID 1 1 1", "PLANE 0 1 0", "BOX 1 1 1",
                          "ROTATION 0 0 0 1", "METALLIC", "DIELECTRIC", "IOR 1.5"}) {
    EXPECT_TRUE(fails_at(decode_text_scene(with_inserted(10, cmd)), 10, "before any NEW_PRIMITIVE")) << cmd;
  }
  for (const char* cmd : {"LIGHT_INTENSITY 1 1 1", "LIGHT_DIRECTION 0 1 0", "LIGHT_POSITION 0 1 0",
                          "LIGHT_ATTENUATION 1 0 0"}) {
    EXPECT_TRUE(fails_at(decode_text_scene(with_inserted(10, cmd)), 10, "before any NEW_LIGHT")) << cmd;
  }
}

TEST(SceneText, incomplete_primitives_lights_and_camera_are_errors) {
  EXPECT_TRUE(fails_at(decode_text_scene(with_inserted(13, "NEW_PRIMITIVE")), 13, "has no shape"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(11, "")), 10, "neither LIGHT_DIRECTION nor LIGHT_POSITION"));
  EXPECT_TRUE(fails_at(decode_text_scene(with_line(12, "")), 10, "no LIGHT_INTENSITY"));
  // Missing whole-scene commands have no line: the last line is innocent.
  for (const auto& [line, what] : {std::pair{1, "the scene has no DIMENSIONS"}, {9, "the scene has no CAMERA_FOV_X"}}) {
    const SceneDecode d = decode_text_scene(with_line(line, ""));
    ASSERT_EQ(d.errors.size(), 1u) << issues(d.errors);
    EXPECT_TRUE(d.errors[0].scene_wide);
    EXPECT_EQ(d.errors[0].line, 0);
    EXPECT_EQ(d.errors[0].message, what);
    EXPECT_EQ(api::describe(d.errors[0]), what);  // no "line N: ", no "(root): "
  }
}

// The issue's case: a mistyped required command is the error, at its own
// line, first in the list, with the name it was meant to be; no error blames
// the last line and no warning repeats it.
TEST(SceneText, a_typo_of_a_missing_command_is_the_error_at_its_line) {
  auto lines = kBase;
  lines[4] = "CAMERA_POSITON 0 1.5 0";  // line 5
  lines.push_back("LIGHT_DIR 1 2 3");    // line 17: unknown, like nothing: stays a warning
  for (const bool strict : {false, true}) {
    DecodeOptions o;
    o.strict = strict;
    const SceneDecode d = decode_text_scene(join(lines), o);
    ASSERT_FALSE(d.errors.empty());
    EXPECT_EQ(d.errors[0].line, 5) << issues(d.errors);
    EXPECT_EQ(d.errors[0].message,
              "unknown command 'CAMERA_POSITON': did you mean CAMERA_POSITION? (the scene has no CAMERA_POSITION)");
    for (const auto& e : d.errors) EXPECT_NE(e.line, 16) << issues(d.errors);
    for (const auto& w : d.warnings) EXPECT_NE(w.line, 5) << issues(d.warnings);
    EXPECT_EQ(d.errors.size(), strict ? 2u : 1u) << issues(d.errors);  // strict: LIGHT_DIR too
  }
}

TEST(SceneText, typos_inside_a_primitive_or_light_explain_what_it_lacks) {
  const SceneDecode shape = decode_text_scene(with_line(14, "ELIPSOID 1 2 3"));
  ASSERT_EQ(shape.errors.size(), 1u) << issues(shape.errors);
  EXPECT_TRUE(fails_at(shape, 14, "did you mean ELLIPSOID? (NEW_PRIMITIVE has no shape"));
  const SceneDecode light = decode_text_scene(with_line(12, "LIGHT_INTENSITI 1 1 1"));
  ASSERT_EQ(light.errors.size(), 1u) << issues(light.errors);
  EXPECT_TRUE(fails_at(light, 12, "did you mean LIGHT_INTENSITY? (NEW_LIGHT has no LIGHT_INTENSITY)"));
}

TEST(SceneText, unknown_commands_close_to_a_known_one_suggest_it) {
  const std::pair<const char*, const char*> cases[] = {
      {"COLOUR 1 1 1", "did you mean COLOR?"},     {"color 1 1 1", "did you mean COLOR?"},
      {"POSITOIN 0 0 0", "did you mean POSITION?"}, {"IOT 1.5", "did you mean IOR?"},
  };
  for (const auto& [text, hint] : cases) {
    const SceneDecode d = decode_text_scene(with_inserted(17, text));
    ASSERT_TRUE(d.ok()) << text << issues(d.errors);
    ASSERT_EQ(d.warnings.size(), 1u) << text;
    EXPECT_NE(d.warnings[0].message.find(hint), std::string::npos) << d.warnings[0].message;
  }
  for (const char* far : {"SHININESS 3", "XY 1", "LIGHT_DIR 1 2 3"}) {
    const SceneDecode d = decode_text_scene(with_inserted(17, far));
    ASSERT_EQ(d.warnings.size(), 1u) << far;
    EXPECT_EQ(d.warnings[0].message.find("did you mean"), std::string::npos) << d.warnings[0].message;
  }
}

// '#' starts a comment, on its own line or after a command: never a warning,
// never an error, also when strict.
TEST(SceneText, hash_starts_a_comment) {
  auto lines = kBase;
  lines.insert(lines.begin() + 2, "# a comment");
  lines.insert(lines.begin() + 3, "   #NEW_PRIMITIVE");
  lines.back() = "COLOR 1 0 0 # red";
  for (const bool strict : {false, true}) {
    DecodeOptions o;
    o.strict = strict;
    const SceneDecode d = decode_text_scene(join(lines), o);
    ASSERT_TRUE(d.ok()) << issues(d.errors);
    EXPECT_TRUE(d.warnings.empty()) << issues(d.warnings);
    EXPECT_EQ(d.scene->objects.size(), 1u);
    expect_vec3_eq(d.scene->objects[0].color, {1.0f, 0.0f, 0.0f}, "color");
  }
}

// A refused value is one mistake: it must not also count as the command
// missing ("the scene has no CAMERA_FORWARD", "NEW_PRIMITIVE has no shape").
TEST(SceneText, one_error_per_bad_line) {
  const std::pair<int, const char*> bad[] = {
      {1, "DIMENSIONS 100000 100000"}, {1, "DIMENSIONS x 48"},        {8, "CAMERA_FORWARD 0 0 0"},
      {5, "CAMERA_POSITION 0 nan 0"},  {9, "CAMERA_FOV_X 7"},          {11, "LIGHT_DIRECTION 0 0 0"},
      {12, "LIGHT_INTENSITY 1 1"},     {14, "ELLIPSOID -1 1 1"},       {14, "PLANE 0 0 0"},
  };
  for (const auto& [line, text] : bad) {
    const SceneDecode d = decode_text_scene(with_line(line, text));
    EXPECT_TRUE(fails_at(d, line, "")) << text;
    EXPECT_EQ(d.errors.size(), 1u) << text << ":\n" << issues(d.errors);
  }
}

// What the course's bot sends: unknown commands, '#' lines, extra arguments.
std::string messy_scene() {
  auto lines = kBase;
  lines.insert(lines.begin() + 4, "LIGHT_DIR 1 2 3");      // line 5: unknown command
  lines.insert(lines.begin() + 5, "# a comment");          // line 6: a comment
  lines.insert(lines.begin() + 6, "SHININESS 7");          // line 7: unknown command
  lines[11] = "CAMERA_FOV_X 1.5708 1.75217";               // line 12: extra argument
  lines.push_back("COLOR 0.5 0.25 1 7");                   // line 20: extra argument
  return join(lines);
}

TEST(SceneText, lenient_reading_warns_with_line_numbers) {
  const SceneDecode d = decode_text_scene(messy_scene());
  ASSERT_TRUE(d.ok()) << issues(d.errors);
  std::vector<int> lines;
  for (const auto& w : d.warnings) lines.push_back(w.line);
  EXPECT_EQ(lines, (std::vector<int>{5, 7, 12, 20})) << issues(d.warnings);
  ASSERT_EQ(d.warnings.size(), 4u);
  EXPECT_NE(d.warnings[0].message.find("unknown command 'LIGHT_DIR'"), std::string::npos);
  EXPECT_NE(d.warnings[1].message.find("'SHININESS'"), std::string::npos);
  EXPECT_NE(d.warnings[2].message.find("CAMERA_FOV_X takes 1 argument, got 2"), std::string::npos);
  EXPECT_EQ(api::describe(d.warnings[0]).rfind("line 5: ", 0), 0u) << api::describe(d.warnings[0]);
  // The extra arguments are skipped, the rest of the command is kept.
  EXPECT_EQ(d.scene->camera.fov_x, 1.5708f);
  expect_vec3_eq(d.scene->objects[0].color, {0.5f, 0.25f, 1.0f}, "color");
  EXPECT_EQ(d.scene->objects.size(), 1u);
}

TEST(SceneText, strict_reading_turns_warnings_into_errors) {
  DecodeOptions strict;
  strict.strict = true;
  const SceneDecode d = decode_text_scene(messy_scene(), strict);
  EXPECT_FALSE(d.ok());
  EXPECT_FALSE(d.over_limit);
  for (const int line : {5, 7, 12, 20}) EXPECT_TRUE(fails_at(d, line, "")) << "line " << line;
  EXPECT_EQ(d.errors.size(), 4u) << issues(d.errors);
  EXPECT_TRUE(d.warnings.empty()) << issues(d.warnings);
  // And a clean scene is still fine when strict.
  EXPECT_TRUE(decode_text_scene(join(kBase), strict).ok());
}

TEST(SceneText, negative_quaternion_w_is_accepted_silently) {
  const SceneDecode d = decode_text_scene(with_inserted(17, "ROTATION 0.158734 0.779867 -0.499021 -0.342911"));
  ASSERT_TRUE(d.ok()) << issues(d.errors);
  EXPECT_TRUE(d.warnings.empty()) << issues(d.warnings);
  EXPECT_EQ(d.scene->objects[0].rotation.w, -0.342911f);
  EXPECT_EQ(d.scene->objects[0].rotation.x, 0.158734f);
}

TEST(SceneText, many_bad_lines_give_a_bounded_error_list) {
  auto lines = kBase;
  for (int i = 0; i < 1000; ++i) lines.push_back("COLOR x y z");
  const SceneDecode d = decode_text_scene(join(lines));
  EXPECT_FALSE(d.ok());
  EXPECT_LE(d.errors.size(), 100u);
  EXPECT_TRUE(fails_at(d, 17, "is not a number"));
}

TEST(SceneText, binary_garbage_does_not_crash) {
  std::string junk;
  for (int i = 0; i < 4096; ++i) junk.push_back(static_cast<char>((i * 7919) & 0xff));
  const SceneDecode d = decode_text_scene(junk);
  EXPECT_FALSE(d.ok());
  EXPECT_FALSE(decode_text_scene("").ok());
}

}  // namespace
}  // namespace rt::test
