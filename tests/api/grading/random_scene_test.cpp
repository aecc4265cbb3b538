// Random course scenes (api/grading/random_scene.h): what the generator
// promises, checked on the decoded scenes rather than on the text's looks.
//   - determinism: the same (homework, seed, version) gives the same bytes,
//     pinned by a hash; other seeds and homeworks give other scenes;
//   - contents: the image size, the camera (orthonormal, above the scene,
//     looking at it), the lights of homework 2 (1-2 directional, 0-3 point),
//     the primitives, materials and IORs, rotations of either sign, the
//     path-traced homeworks' SAMPLES and their one guaranteed emitter, each
//     value in the range the generator draws it from;
//   - the bot's format noise (comment lines, unknown commands, one extra
//     argument) is there, each piece is reported as one warning, and it is
//     only noise: the text without it decodes strictly to the same scene;
//   - the renders are pictures: objects cover pixels that the background
//     alone does not, homework 2's lights change the image, and homework
//     3/5's emitters light it.

#include <cmath>
#include <cstdint>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "api/grading/random_scene.h"
#include "api/codecs/scene_text.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

// ------------------------------------------------------------ the text

struct TextLine {
  std::string command;
  std::vector<std::string> args;
};

// The arguments each command of the course format takes (the generator
// writes no other known command).
const std::map<std::string, std::size_t>& arity() {
  static const std::map<std::string, std::size_t> a = {
      {"DIMENSIONS", 2},       {"RAY_DEPTH", 1},        {"SAMPLES", 1},         {"BG_COLOR", 3},
      {"CAMERA_POSITION", 3},  {"CAMERA_RIGHT", 3},     {"CAMERA_UP", 3},       {"CAMERA_FORWARD", 3},
      {"CAMERA_FOV_X", 1},     {"AMBIENT_LIGHT", 3},    {"NEW_LIGHT", 0},       {"LIGHT_DIRECTION", 3},
      {"LIGHT_POSITION", 3},   {"LIGHT_ATTENUATION", 3}, {"LIGHT_INTENSITY", 3}, {"NEW_PRIMITIVE", 0},
      {"PLANE", 3},            {"ELLIPSOID", 3},        {"BOX", 3},             {"TRIANGLE", 9},
      {"POSITION", 3},         {"ROTATION", 4},         {"COLOR", 3},           {"METALLIC", 0},
      {"DIELECTRIC", 0},       {"IOR", 1},              {"EMISSION", 3}};
  return a;
}

// What the bot's noise may add (random_scene.cpp's lists).
const std::set<std::string> kUnknownCommands = {"SPECULAR", "ROUGHNESS", "SHININESS", "TEXTURE", "GAMMA"};

struct Noise {
  int comments = 0;  // comment lines after the header
  int unknown = 0;   // lines of an unknown command
  int extra = 0;     // known commands with one argument too many
  std::string clean; // the text without any of it
};

// Splits the text, counts its noise and writes the text without it.
// Anything that is neither the course format nor the bot's noise fails.
Noise read_noise(const std::string& text, const std::string& what) {
  Noise n;
  std::istringstream in(text);
  std::string raw;
  bool header = true;
  while (std::getline(in, raw)) {
    if (header) {  // the version comment is the first line, not noise
      header = false;
      n.clean += raw + "\n";
      continue;
    }
    if (raw.empty()) {
      n.clean += "\n";
      continue;
    }
    if (raw[0] == '#') {
      ++n.comments;
      continue;
    }
    std::istringstream words(raw);
    TextLine l;
    words >> l.command;
    for (std::string w; words >> w;) l.args.push_back(w);
    const auto a = arity().find(l.command);
    if (a == arity().end()) {
      EXPECT_TRUE(kUnknownCommands.count(l.command)) << what << ": an unexpected command: " << raw;
      ++n.unknown;
      continue;
    }
    EXPECT_TRUE(l.args.size() == a->second || l.args.size() == a->second + 1)
        << what << ": " << l.args.size() << " arguments: " << raw;
    if (l.args.size() == a->second + 1) {
      ++n.extra;
      l.args.pop_back();
    }
    n.clean += l.command;
    for (const std::string& s : l.args) n.clean += " " + s;
    n.clean += "\n";
  }
  return n;
}

std::size_t count_lines(const std::string& text, const std::string& line_start) {
  std::size_t n = 0;
  for (std::size_t at = text.find("\n" + line_start); at != std::string::npos; at = text.find("\n" + line_start, at + 1)) {
    ++n;
  }
  return n;
}

// FNV-1a, 64 bits: a fingerprint of the generator's bytes.
std::uint64_t fnv1a(const std::string& s, std::uint64_t h = 0xcbf29ce484222325ULL) {
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ULL;
  return h;
}

// ------------------------------------------------------------ the scene

bool in(float v, double lo, double hi, double slack = 1e-5) { return v >= lo - slack && v <= hi + slack; }
bool in(const glm::vec3& v, double lo, double hi) { return in(v.x, lo, hi) && in(v.y, lo, hi) && in(v.z, lo, hi); }
bool in(const glm::vec3& v, glm::vec3 lo, glm::vec3 hi) {
  return in(v.x, lo.x, hi.x) && in(v.y, lo.y, hi.y) && in(v.z, lo.z, hi.z);
}

// Counts over a homework's seeds, for the shares the generator draws.
struct Tally {
  int scenes = 0, grounds = 0, primitives = 0, rotated = 0, negative_w = 0;
  int metallic = 0, dielectric = 0, triangles = 0, emitting_primitives = 0;
  std::set<std::size_t> directional_counts, point_counts;
  Noise noise;  // summed (clean unused)
};

// Everything random_scene.cpp promises of one decoded scene of homework hw.
void expect_scene_as_generated(const Scene& s, int hw, const std::string& what, Tally& t) {
  const bool path = hw == 3 || hw == 5;
  ++t.scenes;
  // The image and the render settings.
  EXPECT_TRUE(s.width >= 320 && s.width <= 800) << what << ": width " << s.width;
  EXPECT_GE(s.height, int(std::floor(s.width * 0.6))) << what;
  EXPECT_LE(s.height, int(std::floor(s.width * 0.9))) << what;
  EXPECT_EQ(s.integrator, hw == 1 ? Integrator::flat : hw == 2 ? Integrator::whitted : Integrator::path) << what;
  if (hw == 1) {
    EXPECT_EQ(s.ray_depth, 8) << what << ": the default, no RAY_DEPTH";
  } else {
    EXPECT_TRUE(s.ray_depth >= 3 && s.ray_depth <= 8) << what << ": RAY_DEPTH " << s.ray_depth;
  }
  if (path) {
    EXPECT_TRUE(s.samples == 16 || s.samples == 32 || s.samples == 48 || s.samples == 64) << what << ": " << s.samples;
    EXPECT_TRUE(in(s.background, 0.0, 0.3)) << what << ": " << str(s.background);
  } else {
    EXPECT_EQ(s.samples, 1) << what;
    EXPECT_TRUE(in(s.background, 0.0, 1.0)) << what << ": " << str(s.background);
  }

  // The camera: an orthonormal frame (as printed, 6 digits), above its
  // target, looking at the middle of the scene from 4.5 to 14 units.
  const Camera& c = s.camera;
  const float tol = 1e-4f;
  EXPECT_NEAR(glm::length(c.forward), 1.0f, tol) << what;
  EXPECT_NEAR(glm::length(c.right), 1.0f, tol) << what;
  EXPECT_NEAR(glm::length(c.up), 1.0f, tol) << what;
  EXPECT_NEAR(glm::dot(c.forward, c.right), 0.0f, tol) << what;
  EXPECT_NEAR(glm::dot(c.forward, c.up), 0.0f, tol) << what;
  EXPECT_NEAR(glm::dot(c.right, c.up), 0.0f, tol) << what;
  EXPECT_EQ(c.right.y, 0.0f) << what << ": a level camera";
  EXPECT_GT(c.up.y, 0.0f) << what;
  EXPECT_LT(c.forward.y, 0.0f) << what << ": looking down from above the target";
  EXPECT_TRUE(in(c.fov_x, 0.6, 1.6)) << what << ": fov " << c.fov_x;
  // The target is within sqrt(3) of (0, 0.5, 0), in front of the camera.
  const glm::vec3 centre(0.0f, 0.5f, 0.0f);
  const glm::vec3 to_centre = centre - c.position;
  const float along = glm::dot(to_centre, c.forward);
  const float off_axis = glm::length(to_centre - along * c.forward);
  EXPECT_GT(along, 0.0f) << what << ": the scene is behind the camera";
  EXPECT_LE(off_axis, 1.7321f + 1e-3f) << what << ": the camera looks past the scene";
  EXPECT_TRUE(glm::length(to_centre) >= 4.5f && glm::length(to_centre) <= 14.0f) << what << ": distance " << glm::length(to_centre);

  // The lights: homework 2's 1-2 directional then 0-3 point lights; none in the others.
  if (hw == 2) {
    EXPECT_TRUE(in(s.ambient, 0.0, 0.4)) << what << ": " << str(s.ambient);
    std::size_t directional = 0, point = 0;
    for (std::size_t i = 0; i < s.lights.size(); ++i) {
      const Light& l = s.lights[i];
      const std::string lw = what + " light " + std::to_string(i);
      EXPECT_TRUE(in(l.intensity, 0.0, 2.0)) << lw << ": " << str(l.intensity);
      if (l.type == LightType::directional) {
        EXPECT_EQ(point, 0u) << lw << ": directional lights come first";
        ++directional;
        EXPECT_GT(l.direction.y, 0.0f) << lw << ": the light is above";
        EXPECT_NEAR(glm::length(l.direction), 1.0f, tol) << lw;
      } else {
        ++point;
        EXPECT_TRUE(in(l.position, glm::vec3(-5, 0.5, -5), glm::vec3(5, 5, 5))) << lw << ": " << str(l.position);
        EXPECT_TRUE(in(l.attenuation, glm::vec3(0.5, 0, 0), glm::vec3(1, 0.1, 0.1))) << lw << ": "
                                                                                      << str(l.attenuation);
      }
    }
    EXPECT_TRUE(directional >= 1 && directional <= 2) << what << ": " << directional << " directional lights";
    EXPECT_LE(point, 3u) << what;
    t.directional_counts.insert(directional);
    t.point_counts.insert(point);
  } else {
    EXPECT_TRUE(s.lights.empty()) << what << ": " << s.lights.size() << " lights";
    EXPECT_EQ(s.ambient, glm::vec3(0.0f)) << what;
  }

  // The primitives: an optional ground plane first, 3-9 others, and for the
  // path-traced homeworks a last, glowing ellipsoid.
  std::size_t first = 0, last = s.objects.size();
  if (!s.objects.empty() && s.objects[0].shape == ShapeType::plane) {
    ++t.grounds;
    const Object& g = s.objects[0];
    EXPECT_GT(g.size.y / glm::length(g.size), 0.94f) << what << ": the ground is nearly level";
    EXPECT_TRUE(in(g.position, glm::vec3(-0.5, -1.5, -0.5), glm::vec3(0.5, -0.5, 0.5))) << what;
    EXPECT_TRUE(in(g.color, 0.0, 1.0)) << what;
    EXPECT_NE(g.material, Material::dielectric) << what;
    if (hw == 1) {
      EXPECT_EQ(g.material, Material::diffuse) << what;
    }
    first = 1;
  }
  if (path) {
    ASSERT_GT(last, first) << what << ": no emitter";
    const Object& e = s.objects[--last];
    EXPECT_EQ(e.shape, ShapeType::ellipsoid) << what;
    EXPECT_EQ(e.color, glm::vec3(1.0f)) << what;
    EXPECT_TRUE(e.emission.x == e.emission.y && e.emission.y == e.emission.z && in(e.emission.x, 3.0, 10.0))
        << what << ": the guaranteed emitter's EMISSION " << str(e.emission);
    EXPECT_TRUE(in(e.size, 0.3, 1.0)) << what;
    EXPECT_TRUE(in(e.position, glm::vec3(-3, 3, -3), glm::vec3(3, 6, 3))) << what << ": " << str(e.position);
  }
  const std::size_t others = last - first;
  EXPECT_TRUE(others >= 3 && others <= 9) << what << ": " << others << " primitives";
  for (std::size_t i = first; i < last; ++i) {
    const Object& o = s.objects[i];
    const std::string ow = what + " object " + std::to_string(i);
    ++t.primitives;
    if (o.shape == ShapeType::triangle) {
      EXPECT_EQ(hw, 5) << ow << ": a TRIANGLE outside homework 5";
      ++t.triangles;
      for (const glm::vec3& v : o.vertices) EXPECT_TRUE(in(v, -2.25, 2.5)) << ow << ": vertex " << str(v);
      const glm::vec3 n = glm::cross(o.vertices[1] - o.vertices[0], o.vertices[2] - o.vertices[0]);
      EXPECT_GT(glm::dot(n, n), 0.0f) << ow << ": zero area";
    } else {
      EXPECT_TRUE(o.shape == ShapeType::ellipsoid || o.shape == ShapeType::box) << ow << ": shape " << int(o.shape);
      EXPECT_TRUE(in(o.size, 0.3, 1.6)) << ow << ": size " << str(o.size);
    }
    EXPECT_TRUE(in(o.position, glm::vec3(-4, -0.5, -4), glm::vec3(4, 4, 4))) << ow << ": " << str(o.position);
    EXPECT_TRUE(in(o.color, 0.0, 1.0)) << ow << ": " << str(o.color);
    if (o.rotation != glm::quat(1.0f, 0.0f, 0.0f, 0.0f)) {
      ++t.rotated;
      EXPECT_NEAR(glm::length(o.rotation), 1.0f, 2e-5f) << ow << ": a unit quaternion";
      if (o.rotation.w < 0) ++t.negative_w;
    }
    if (hw == 1) {
      EXPECT_EQ(o.material, Material::diffuse) << ow << ": flat scenes have no materials";
    }
    t.metallic += o.material == Material::metallic;
    if (o.material == Material::dielectric) {
      ++t.dielectric;
      EXPECT_TRUE(in(o.ior, 1.1, 2.0)) << ow << ": IOR " << o.ior;
    } else {
      EXPECT_EQ(o.ior, 1.5f) << ow << ": an IOR without DIELECTRIC";
    }
    if (path) {
      EXPECT_TRUE(in(o.emission, 0.0, 6.0)) << ow << ": " << str(o.emission);
      t.emitting_primitives += o.emission != glm::vec3(0.0f);
    } else {
      EXPECT_EQ(o.emission, glm::vec3(0.0f)) << ow << ": EMISSION outside homeworks 3 and 5";
    }
  }
}

// Decodes one generated scene, checks its noise and contents; the scene.
std::optional<Scene> check_one(int hw, std::uint64_t seed, Tally& t) {
  const std::string what = "hw " + std::to_string(hw) + " seed " + std::to_string(seed);
  const std::string text = *api::random_scene(hw, seed);
  const api::SceneDecode d = api::decode_text_scene(text);
  EXPECT_TRUE(d.ok()) << what << ": " << describe_errors(d) << "\n" << text;
  if (!d.ok()) return std::nullopt;

  // The noise: every unknown command and extra argument is one warning,
  // and there are no other warnings.
  const Noise n = read_noise(text, what);
  std::size_t unknown = 0, extra = 0;
  for (const auto& w : d.warnings) {
    if (w.message.find("unknown command") != std::string::npos) ++unknown;
    else if (w.message.find("the extra skipped") != std::string::npos) ++extra;
    else ADD_FAILURE() << what << ": an unexpected warning: " << w.message;
  }
  EXPECT_EQ(unknown, std::size_t(n.unknown)) << what;
  EXPECT_EQ(extra, std::size_t(n.extra)) << what;
  t.noise.comments += n.comments;
  t.noise.unknown += n.unknown;
  t.noise.extra += n.extra;
  // ... and only noise: without it the text is strict course format, the same scene.
  api::DecodeOptions strict;
  strict.strict = true;
  const api::SceneDecode clean = api::decode_text_scene(n.clean, strict);
  EXPECT_TRUE(clean.ok()) << what << ": " << describe_errors(clean) << "\n" << n.clean;
  EXPECT_TRUE(clean.warnings.empty()) << what;
  if (clean.ok()) expect_scenes_equal(*clean.scene, *d.scene, what + " without its noise");

  // Every NEW_PRIMITIVE and NEW_LIGHT is one decoded object / light (a
  // commented-out "#NEW_LIGHT" is not).
  EXPECT_EQ(d.scene->objects.size(), count_lines(text, "NEW_PRIMITIVE\n")) << what;
  EXPECT_EQ(d.scene->lights.size(), count_lines(text, "NEW_LIGHT\n")) << what;

  expect_scene_as_generated(*d.scene, hw, what, t);
  return d.scene;
}

// The share of pixels in which two renders differ.
double share_differing(const Image8& a, const Image8& b) {
  EXPECT_EQ(a.rgb.size(), b.rgb.size());
  std::size_t n = 0;
  for (std::size_t p = 0; p + 2 < a.rgb.size(); p += 3) {
    n += a.rgb[p] != b.rgb[p] || a.rgb[p + 1] != b.rgb[p + 1] || a.rgb[p + 2] != b.rgb[p + 2];
  }
  return double(n) / double(a.rgb.size() / 3);
}

double mean_value(const Image8& img) {
  double sum = 0;
  for (std::uint8_t v : img.rgb) sum += v;
  return sum / double(img.rgb.size());
}

// ------------------------------------------------------------ the tests

TEST(RandomScene, SameSeedSameBytesOtherSeedOtherScene) {
  for (int hw : {1, 2, 3, 5}) {
    std::set<std::string> seen;
    for (std::uint64_t seed = 0; seed < 50; ++seed) {
      const auto a = api::random_scene(hw, seed), b = api::random_scene(hw, seed);
      ASSERT_TRUE(a && b) << hw;
      EXPECT_EQ(*a, *b) << "hw " << hw << " seed " << seed;
      EXPECT_EQ(a->rfind("# rt-random-scene v" + std::to_string(api::kRandomSceneVersion) + " homework " +
                             std::to_string(hw) + " seed " + std::to_string(seed) + "\n",
                         0),
                0u);
      // Other seeds give other scenes, not just another header line.
      EXPECT_TRUE(seen.insert(a->substr(a->find('\n'))).second) << "hw " << hw << " seed " << seed << " repeats";
    }
  }
  // The same seed of another homework is another scene.
  EXPECT_NE(api::random_scene(2, 7)->substr(30), api::random_scene(3, 7)->substr(30));
  EXPECT_FALSE(api::random_scene(4, 1));
  EXPECT_FALSE(api::random_scene(0, 1));
  EXPECT_FALSE(api::random_scene(6, 1));
  for (int hw : {1, 2, 3, 5}) EXPECT_TRUE(api::random_scene_homework_supported(hw)) << hw;
  for (int hw : {0, 4, 6, -1}) EXPECT_FALSE(api::random_scene_homework_supported(hw)) << hw;
}

TEST(RandomScene, TheBytesOfThisVersionArePinned) {
  // The version promise: the same (homework, seed) gives the same bytes until
  // kRandomSceneVersion is bumped. A generator change that moves any byte
  // fails here; if it was meant, bump the version and update these.
  ASSERT_EQ(api::kRandomSceneVersion, 1);
  const std::map<int, std::uint64_t> expected = {
      {1, 0x298f80e87ad4bab7ULL}, {2, 0xf988202d8b870e44ULL}, {3, 0x437864ad1c132ab2ULL}, {5, 0xeb0aae99e3131cd4ULL}};
  for (const auto& [hw, hash] : expected) {
    std::uint64_t h = 0xcbf29ce484222325ULL;
    for (std::uint64_t seed = 0; seed < 10; ++seed) h = fnv1a(*api::random_scene(hw, seed), h);
    EXPECT_EQ(h, hash) << "hw " << hw << ": 0x" << std::hex << h;
  }
}

TEST(RandomScene, HomeworksOneAndTwoHaveWhatTheGeneratorPromisesAndRender) {
  for (int hw : {1, 2}) {
    Tally t;
    int pictured = 0, lit = 0;
    for (std::uint64_t seed = 0; seed < 200; ++seed) {
      const std::optional<Scene> decoded = check_one(hw, seed, t);
      ASSERT_TRUE(decoded) << hw << " " << seed;
      // Small renders with the scene's own camera: the objects cover pixels
      // the background alone would not show.
      Scene s = *decoded;
      s.width = 32;
      s.height = 24;
      const Image8 img = render_8bit(s, 1);
      Scene empty = s;
      empty.objects.clear();
      if (share_differing(img, render_8bit(empty, 1)) >= 0.05) ++pictured;
      if (hw == 2) {  // and the lights light them
        Scene dark = s;
        dark.lights.clear();
        if (share_differing(img, render_8bit(dark, 1)) >= 0.05) ++lit;
      }
    }
    const std::string what = "hw " + std::to_string(hw);
    EXPECT_GE(pictured, 185) << what << ": scenes whose objects cover 5 % of the image or more";
    if (hw == 2) {
      EXPECT_GE(lit, 160) << what << ": scenes whose lights change 5 % of the image or more";
    }
    // The shares the generator draws (expected values in the comments; floors well below).
    EXPECT_TRUE(t.grounds > 120 && t.grounds < 195) << what << ": " << t.grounds << " ground planes (~160)";
    EXPECT_GT(t.rotated, t.primitives / 2) << what << ": rotated primitives (~80 %)";
    EXPECT_GT(t.negative_w, t.rotated / 3) << what << ": rotations with negative w (~50 %)";
    if (hw == 2) {
      EXPECT_GT(t.metallic, t.primitives / 6) << what << ": metals (~25 % and some grounds)";
      EXPECT_GT(t.dielectric, t.primitives / 6) << what << ": dielectrics (~25 %)";
      EXPECT_EQ(t.directional_counts, (std::set<std::size_t>{1, 2})) << what;
      EXPECT_EQ(t.point_counts, (std::set<std::size_t>{0, 1, 2, 3})) << what;
    }
    // The bot's noise, over 200 scenes (about 1-2 comment lines, 1 unknown command and 1-2 extra
    // arguments a scene).
    EXPECT_GT(t.noise.comments, 100) << what;
    EXPECT_GT(t.noise.unknown, 70) << what;
    EXPECT_GT(t.noise.extra, 150) << what;
  }
}

TEST(RandomScene, HomeworksThreeAndFiveArePathTracedWithAnEmitterAndRender) {
  for (int hw : {3, 5}) {
    Tally t;
    int glowing = 0;
    for (std::uint64_t seed = 0; seed < 60; ++seed) {
      const std::optional<Scene> decoded = check_one(hw, seed, t);
      ASSERT_TRUE(decoded) << hw << " " << seed;
      // The emitters light the image: brighter than with their emission off.
      Scene s = *decoded;
      s.width = 24;
      s.height = 18;
      s.samples = 4;
      Scene unlit = s;
      for (Object& o : unlit.objects) o.emission = glm::vec3(0.0f);
      if (mean_value(render_8bit(s, 1)) > mean_value(render_8bit(unlit, 1)) + 1.0) ++glowing;
    }
    const std::string what = "hw " + std::to_string(hw);
    EXPECT_GE(glowing, 54) << what << ": scenes their emitters visibly light";
    EXPECT_GT(t.emitting_primitives, t.primitives / 8) << what << ": emitting primitives besides the last (~25 %)";
    EXPECT_GT(t.metallic, t.primitives / 8) << what;
    EXPECT_GT(t.dielectric, t.primitives / 8) << what;
    if (hw == 5) {
      EXPECT_GT(t.triangles, t.primitives / 4) << what << ": TRIANGLE primitives (~40 %)";
    } else {
      EXPECT_EQ(t.triangles, 0) << what;
    }
    EXPECT_GT(t.noise.extra, 30) << what;
  }
}

}  // namespace
}  // namespace rt::test
