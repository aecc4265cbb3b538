// Renders that must be identical to the bit: the same scene in both
// encodings, any thread count or tile size, and a trip through JSON.

#include <cstring>
#include <string>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "api/codecs/scene_json.h"
#include "api/codecs/scene_text.h"
#include "core/image/image_io.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

// Bit equality of the floats (so -0 vs 0 or NaN payloads would count too).
::testing::AssertionResult same_floats(const HdrImage& a, const HdrImage& b) {
  if (a.width != b.width || a.height != b.height || a.rgb.size() != b.rgb.size()) {
    return ::testing::AssertionFailure() << "sizes differ";
  }
  if (std::memcmp(a.rgb.data(), b.rgb.data(), a.rgb.size() * sizeof(float)) == 0) {
    return ::testing::AssertionSuccess();
  }
  std::size_t first = 0;
  while (std::memcmp(&a.rgb[first], &b.rgb[first], sizeof(float)) == 0) ++first;
  const std::size_t px = first / 3;
  return ::testing::AssertionFailure() << "first difference at pixel (" << px % static_cast<std::size_t>(a.width)
                                       << ", " << px / static_cast<std::size_t>(a.width) << "): " << a.rgb[first]
                                       << " vs " << b.rgb[first];
}

TEST(Identity, practice2_text_and_json_render_the_same_png) {
  const auto text_scene = load_course_scene("practice2");
  ASSERT_TRUE(text_scene);
  const auto json_text = read_file(data_dir() / "scenes" / "practice2.json");
  ASSERT_TRUE(json_text);
  const api::SceneDecode json_scene = api::decode_json_scene(*json_text);
  ASSERT_TRUE(json_scene.ok()) << describe_errors(json_scene);
  // The hand-written JSON is the same scene, field by field...
  expect_scenes_equal(*json_scene.scene, *text_scene, "practice2.json vs practice2.txt");
  // ...and renders to the same bytes.
  const std::string a = encode_png(render_8bit(*text_scene));
  const std::string b = encode_png(render_8bit(*json_scene.scene));
  EXPECT_TRUE(a == b) << "PNG bytes differ (" << a.size() << " vs " << b.size() << " bytes)";
}

TEST(Identity, thread_count_does_not_change_a_bit) {
  const auto scene = load_course_scene("practice2");
  ASSERT_TRUE(scene);
  const HdrImage one = render_hdr(*scene, 1);
  const std::string one_png = encode_png(to_8bit(one, scene->integrator));
  for (const int threads : {2, 3}) {
    const HdrImage many = render_hdr(*scene, threads);
    EXPECT_TRUE(same_floats(one, many)) << threads << " threads";
    EXPECT_TRUE(encode_png(to_8bit(many, scene->integrator)) == one_png) << threads << " threads: PNG bytes differ";
  }
}

TEST(Identity, tile_size_does_not_change_a_bit) {
  const auto scene = load_course_scene("hw2_sample");
  ASSERT_TRUE(scene);
  RenderOptions o;
  o.threads = 2;
  const HdrImage reference = render(*scene, o);
  for (const int tile : {1, 7, 100, 100000}) {
    o.tile_size = tile;
    EXPECT_TRUE(same_floats(render(*scene, o), reference)) << "tile size " << tile;
  }
}

class ThroughJson : public ::testing::TestWithParam<std::string> {};

// text -> JSON -> render equals text -> render, in the HDR floats themselves.
TEST_P(ThroughJson, renders_identically) {
  const auto scene = load_course_scene(GetParam());
  ASSERT_TRUE(scene);
  const api::SceneDecode via = api::decode_json_scene(api::encode_json_scene(*scene).dump());
  ASSERT_TRUE(via.ok()) << describe_errors(via);
  EXPECT_TRUE(same_floats(render_hdr(*via.scene), render_hdr(*scene)));
}

INSTANTIATE_TEST_SUITE_P(Course, ThroughJson, ::testing::ValuesIn(course_scene_names()),
                         [](const ::testing::TestParamInfo<std::string>& p) {
                           std::string n = p.param;
                           for (char& c : n) {
                             if (c == '-') c = '_';
                           }
                           return n;
                         });

}  // namespace
}  // namespace rt::test
