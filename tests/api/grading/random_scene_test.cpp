// Random course scenes: same seed -> same bytes; every generated homework 1
// and 2 scene decodes and renders, homework 5's decode with their triangles;
// the bot's format noise is present.

#include <cstdint>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "api/grading/random_scene.h"
#include "api/codecs/scene_text.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

TEST(RandomScene, SameSeedSameBytesOtherSeedOtherScene) {
  for (int hw : {1, 2, 3, 5}) {
    const auto a = api::random_scene(hw, 7), b = api::random_scene(hw, 7), c = api::random_scene(hw, 8);
    ASSERT_TRUE(a && b && c) << hw;
    EXPECT_EQ(*a, *b) << hw;
    EXPECT_NE(*a, *c) << hw;
    EXPECT_EQ(a->rfind("# rt-random-scene v" + std::to_string(api::kRandomSceneVersion) + " homework " +
                           std::to_string(hw) + " seed 7\n",
                       0),
              0u);
  }
  EXPECT_FALSE(api::random_scene(4, 1));
  EXPECT_FALSE(api::random_scene(0, 1));
}

TEST(RandomScene, TwoHundredSeedsOfHomeworkOneAndTwoDecodeAndRender) {
  int negative_w = 0, comments = 0, unknown = 0, extra = 0, dielectric = 0, metallic = 0;
  for (int hw : {1, 2}) {
    for (std::uint64_t seed = 0; seed < 200; ++seed) {
      const std::string text = *api::random_scene(hw, seed);
      const api::SceneDecode d = api::decode_text_scene(text);
      ASSERT_TRUE(d.ok()) << "hw " << hw << " seed " << seed << ": " << describe_errors(d) << "\n" << text;
      Scene s = *d.scene;
      EXPECT_EQ(s.integrator, hw == 1 ? Integrator::flat : Integrator::whitted) << seed;
      for (const auto& w : d.warnings) {
        if (w.message.find("unknown command") != std::string::npos) ++unknown;
        if (w.message.find("extra") != std::string::npos || w.message.find("argument") != std::string::npos) ++extra;
      }
      for (const auto& o : s.objects) {
        if (o.rotation.w < 0) ++negative_w;
        if (o.material == Material::dielectric) ++dielectric;
        if (o.material == Material::metallic) ++metallic;
      }
      if (text.find("\n#") != std::string::npos) ++comments;
      // Small renders: the decoded camera and objects at 24x18.
      s.width = 24;
      s.height = 18;
      const Image8 img = render_8bit(s, 1);
      ASSERT_EQ(img.rgb.size(), 24u * 18u * 3u);
    }
  }
  // The bot's style is there (counts over 400 scenes; each expected well above these floors).
  EXPECT_GT(negative_w, 100);
  EXPECT_GT(comments, 20);
  EXPECT_GT(unknown, 20);
  EXPECT_GT(extra, 20);
  EXPECT_GT(dielectric, 100);
  EXPECT_GT(metallic, 100);
}

TEST(RandomScene, HomeworkThreeAndFiveCarryTheirCommands) {
  // SAMPLES / EMISSION / TRIANGLE are decoded by the path-tracing and
  // triangle branches; here only their presence and the decode of what this
  // branch knows is required (marked: full decode lands with those branches).
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    const std::string t3 = *api::random_scene(3, seed), t5 = *api::random_scene(5, seed);
    EXPECT_NE(t3.find("\nSAMPLES "), std::string::npos);
    EXPECT_NE(t3.find("\nEMISSION "), std::string::npos);
    EXPECT_EQ(t3.find("\nNEW_LIGHT\n"), std::string::npos);
    EXPECT_NE(t3.find("\nEMISSION "), std::string::npos);
    const api::SceneDecode d3 = api::decode_text_scene(t3);
    EXPECT_TRUE(d3.ok()) << seed << ": " << describe_errors(d3);
    (void)t5;
  }
  int triangles = 0;
  for (std::uint64_t seed = 0; seed < 20; ++seed) {
    if (api::random_scene(5, seed)->find("\nTRIANGLE ") != std::string::npos) ++triangles;
  }
  EXPECT_GT(triangles, 10);
}

TEST(RandomScene, HomeworkFiveDecodesWithItsTriangles) {
  // Every TRIANGLE the generator writes has an area (it nudges degenerate
  // ones), so none is dropped: the decoded triangles are the written ones.
  int decoded_triangles = 0;
  for (std::uint64_t seed = 0; seed < 100; ++seed) {
    const std::string text = *api::random_scene(5, seed);
    const api::SceneDecode d = api::decode_text_scene(text);
    ASSERT_TRUE(d.ok()) << seed << ": " << describe_errors(d) << "\n" << text;
    EXPECT_EQ(d.scene->integrator, Integrator::path) << seed;
    std::size_t written = 0;
    for (std::size_t at = text.find("\nTRIANGLE "); at != std::string::npos; at = text.find("\nTRIANGLE ", at + 1)) {
      ++written;
    }
    std::size_t triangles = 0;
    for (const Object& o : d.scene->objects) triangles += o.shape == ShapeType::triangle;
    EXPECT_EQ(triangles, written) << seed;
    for (const auto& w : d.warnings) EXPECT_EQ(w.message.find("zero area"), std::string::npos) << seed;
    decoded_triangles += static_cast<int>(triangles);
    if (seed < 20) {  // and they render (small, one sample: the triangle BVH's path, not its image)
      Scene s = *d.scene;
      s.width = 16;
      s.height = 12;
      s.samples = 1;
      ASSERT_EQ(render_8bit(s, 1).rgb.size(), 16u * 12u * 3u) << seed;
    }
  }
  EXPECT_GT(decoded_triangles, 100);
}

}  // namespace
}  // namespace rt::test
