// Renders of the course scenes against reference images: the official ones
// (practice1, practice2) and consensus renders of student implementations
// (see tests/data/course/SOURCES.txt). On failure the actual, expected and
// diff images are written to RT_TEST_ARTIFACTS/<test name>/.

#include <cstdint>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/metrics/image_compare.h"
#include "core/image/image_io.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

// Pixels "over" are those with a channel off by more than kThreshold (0..255).
constexpr int kThreshold = 8;

struct Tolerance {
  double min_share_exact;    // pixels equal in all channels
  double max_mean_abs_diff;  // over all channels, 0..255
  double max_share_over;     // pixels with a channel off by more than kThreshold
};

// Bit-exact: the flat integrator has no tone mapping for float error to move.
constexpr Tolerance kExact{1.0, 0.0, 0.0};
// Official practice2: float arithmetic reproduces 99.97 % of it exactly; the
// rest are edge pixels where a hit decision flips, so the mean stays tiny.
constexpr Tolerance kPractice2{0.999, 0.01, 0.0005};
// Consensus renders of other implementations: same conventions, different
// float code, so whole edge pixels differ but rarely.
constexpr Tolerance kConsensus{0.0, 0.5, 0.005};

struct GoldenCase {
  std::string name;       // test name suffix
  std::string scene;      // tests/data/course/<scene>.txt
  std::string reference;  // tests/data/course/<reference>
  DepthLimitColor limit;
  Integrator integrator;  // what the text decoder must infer for the scene
  Tolerance tolerance;
};

// Every way the comparison breaks the tolerance, empty when it passes.
std::vector<std::string> violations(const CompareResult& r, const Tolerance& t) {
  std::vector<std::string> v;
  if (r.share_exact() < t.min_share_exact) {
    v.push_back("exact pixels " + std::to_string(100.0 * r.share_exact()) + "% < " +
                std::to_string(100.0 * t.min_share_exact) + "%");
  }
  if (r.mean_abs_diff > t.max_mean_abs_diff) {
    v.push_back("mean abs diff " + std::to_string(r.mean_abs_diff) + " > " +
                std::to_string(t.max_mean_abs_diff));
  }
  if (r.share_over() > t.max_share_over) {
    v.push_back("pixels over " + std::to_string(r.threshold) + ": " + std::to_string(100.0 * r.share_over()) +
                "% > " + std::to_string(100.0 * t.max_share_over) + "%");
  }
  return v;
}

// actual.png, expected.png and diff.png in `dir`; false if any write fails.
bool write_artifacts(const std::filesystem::path& dir, const Image8& actual, const Image8& expected) {
  bool ok = write_file(dir / "actual.png", encode_png(actual));
  ok = write_file(dir / "expected.png", encode_png(expected)) && ok;
  if (actual.width == expected.width && actual.height == expected.height) {
    ok = write_file(dir / "diff.png", encode_png(diff_image(actual, expected, kThreshold))) && ok;
  }
  return ok;
}

class GoldenTest : public ::testing::TestWithParam<GoldenCase> {};

TEST_P(GoldenTest, matches_reference) {
  const GoldenCase& g = GetParam();
  const auto scene = load_course_scene(g.scene);
  ASSERT_TRUE(scene);
  ASSERT_EQ(scene->integrator, g.integrator) << "integrator inferred for " << g.scene;

  const auto ref_bytes = read_file(course_dir() / g.reference);
  ASSERT_TRUE(ref_bytes) << g.reference;
  const DecodeResult ref = decode_image(*ref_bytes, std::int64_t{1} << 24);
  ASSERT_TRUE(ref.image) << g.reference << ": " << ref.error;

  const Image8 actual = render_8bit(*scene, 2, g.limit);
  const Image8& expected = *ref.image;
  const bool same_size = actual.width == expected.width && actual.height == expected.height;
  std::vector<std::string> bad;
  if (!same_size) {
    bad.push_back("size " + std::to_string(actual.width) + "x" + std::to_string(actual.height) +
                  " != reference " + std::to_string(expected.width) + "x" + std::to_string(expected.height));
  } else {
    const CompareResult r = compare_images(actual, expected, kThreshold);
    bad = violations(r, g.tolerance);
    RecordProperty("share_exact", std::to_string(r.share_exact()));
    RecordProperty("mean_abs_diff", std::to_string(r.mean_abs_diff));
    RecordProperty("share_over", std::to_string(r.share_over()));
  }
  if (!bad.empty()) {
    const auto dir = artifact_dir();
    EXPECT_TRUE(write_artifacts(dir, actual, expected)) << "writing artifacts to " << dir;
    std::string all;
    for (const auto& b : bad) all += "  " + b + "\n";
    ADD_FAILURE() << g.scene << " vs " << g.reference << ":\n" << all << "images in " << dir.string();
  }
}

const GoldenCase kCases[] = {
    {"practice1", "practice1", "practice1.png", DepthLimitColor::background, Integrator::flat, kExact},
    {"practice2", "practice2", "practice2.png", DepthLimitColor::background, Integrator::whitted, kPractice2},
    {"scene_002_bg", "scene-002", "scene-002.bg-at-depth-limit.png", DepthLimitColor::background,
     Integrator::whitted, kConsensus},
    {"scene_002_black", "scene-002", "scene-002.black-at-depth-limit.png", DepthLimitColor::black,
     Integrator::whitted, kConsensus},
    {"scene_003_bg", "scene-003", "scene-003.bg-at-depth-limit.png", DepthLimitColor::background,
     Integrator::whitted, kConsensus},
    {"scene_003_black", "scene-003", "scene-003.black-at-depth-limit.png", DepthLimitColor::black,
     Integrator::whitted, kConsensus},
    {"scene_004_bg", "scene-004", "scene-004.bg-at-depth-limit.png", DepthLimitColor::background,
     Integrator::whitted, kConsensus},
    {"scene_004_black", "scene-004", "scene-004.black-at-depth-limit.png", DepthLimitColor::black,
     Integrator::whitted, kConsensus},
    {"hw2_sample_bg", "hw2_sample", "hw2_sample.bg-at-depth-limit.png", DepthLimitColor::background,
     Integrator::whitted, kConsensus},
    {"hw2_sample_black", "hw2_sample", "hw2_sample.black-at-depth-limit.png", DepthLimitColor::black,
     Integrator::whitted, kConsensus},
    // fail1 has none of RAY_DEPTH, AMBIENT_LIGHT, NEW_LIGHT: lecture 1's flat colours.
    {"fail1_flat", "fail1", "fail1.hw1.png", DepthLimitColor::background, Integrator::flat, kExact},
};

INSTANTIATE_TEST_SUITE_P(Course, GoldenTest, ::testing::ValuesIn(kCases),
                         [](const ::testing::TestParamInfo<GoldenCase>& p) { return p.param.name; });

// The harness itself: a test that cannot fail proves nothing, so check that a
// perturbed image breaks each tolerance and that the artifacts are real PNGs.
TEST(GoldenHarness, flags_each_tolerance) {
  Image8 a{10, 10, std::vector<std::uint8_t>(300, 100)};
  Image8 b = a;
  EXPECT_TRUE(violations(compare_images(a, b), kExact).empty());

  b.rgb[0] = 101;  // one pixel off by 1: no longer exact, not over
  auto v = violations(compare_images(a, b), kExact);
  ASSERT_EQ(v.size(), 2u);  // exact share and mean
  EXPECT_NE(v[0].find("exact pixels"), std::string::npos);
  EXPECT_NE(v[1].find("mean abs diff"), std::string::npos);

  b.rgb[0] = 109;  // off by 9 > 8: 1 % of the pixels over
  v = violations(compare_images(a, b), kConsensus);
  ASSERT_EQ(v.size(), 1u);
  EXPECT_NE(v[0].find("pixels over 8"), std::string::npos);

  b.rgb[0] = 108;  // off by exactly the threshold is not over
  EXPECT_TRUE(violations(compare_images(a, b), kConsensus).empty());
}

TEST(GoldenHarness, artifacts_are_decodable_pngs) {
  TempDir tmp;
  Image8 a{4, 3, std::vector<std::uint8_t>(36, 10)};
  Image8 b = a;
  b.rgb[5] = 200;
  ASSERT_TRUE(write_artifacts(tmp.path(), a, b));
  for (const char* name : {"actual.png", "expected.png", "diff.png"}) {
    const auto bytes = read_file(tmp.path() / name);
    ASSERT_TRUE(bytes) << name;
    const DecodeResult d = decode_image(*bytes, 100);
    ASSERT_TRUE(d.image) << name << ": " << d.error;
    EXPECT_EQ(d.image->width, 4);
    EXPECT_EQ(d.image->height, 3);
  }
  const DecodeResult diff = decode_image(*read_file(tmp.path() / "diff.png"), 100);
  ASSERT_TRUE(diff.image);
  // Pixel 1 differs by 190 (red), the rest are equal (black).
  EXPECT_GT(diff.image->rgb[3], 128);
  EXPECT_EQ(diff.image->rgb[0], 0);
  EXPECT_EQ(diff.image->rgb[1], 0);
  EXPECT_EQ(diff.image->rgb[2], 0);
}

}  // namespace
}  // namespace rt::test
