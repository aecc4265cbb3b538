// The real rt-render binary, as the course's grading bot runs it: output
// formats, standard input and output, and the exit codes 0 / 1 / 2.

#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <cstring>
#include <string>

#include <nlohmann/json.hpp>

#include <gtest/gtest.h>

#include "api/codecs/scene_json.h"
#include "api/codecs/scene_text.h"
#include "core/image/image_io.h"
#include "core/render/renderer.h"
#include "tests/core/support/test_support.h"

namespace rt::test {
namespace {

constexpr std::int64_t kMaxPixels = std::int64_t{1} << 24;

std::string quote(const std::string& s) {
  std::string q = "'";
  for (const char c : s) {
    if (c == '\'') q += "'\\''";
    else q += c;
  }
  return q + "'";
}

struct CliRun {
  int exit_code = -1;
  std::string out;  // standard output
  std::string err;  // standard error
};

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    // practice2 at 96x54: every feature of the whitted integrator, in milliseconds.
    auto text = read_file(course_dir() / "practice2.txt");
    ASSERT_TRUE(text);
    ASSERT_EQ(text->rfind("DIMENSIONS 1920 1080\n", 0), 0u);
    text->replace(0, std::strlen("DIMENSIONS 1920 1080"), "DIMENSIONS 96 54");
    small_ = path("small.txt");
    ASSERT_TRUE(write_file(small_, *text));
    const api::SceneDecode d = api::decode_text_scene(*text);
    ASSERT_TRUE(d.ok());
    small_scene_ = *d.scene;
  }

  [[nodiscard]] std::string path(const std::string& name) const { return (tmp_.path() / name).string(); }

  // rt-render with `args` (already quoted where needed), stdin from a file or /dev/null.
  CliRun run(const std::string& args, const std::string& stdin_path = "/dev/null") const {
    const std::string out = path("stdout"), err = path("stderr");
    const std::string cmd = quote(RT_RENDER_BIN) + " " + args + " < " + quote(stdin_path) + " > " + quote(out) +
                            " 2> " + quote(err);
    const int status = std::system(cmd.c_str());
    CliRun r;
    r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    r.out = read_file(out).value_or("");
    r.err = read_file(err).value_or("");
    return r;
  }

  // A scene file in the scratch directory.
  std::string scene_file(const std::string& name, const std::string& text) const {
    const std::string p = path(name);
    EXPECT_TRUE(write_file(p, text));
    return p;
  }

  // The small scene with line `n` (1-based) replaced, as a file.
  std::string small_with_line(int n, const std::string& line) const {
    const std::string text = read_file(small_).value_or("");
    std::string out;
    std::size_t pos = 0;
    for (int i = 1; pos < text.size(); ++i) {
      std::size_t nl = text.find('\n', pos);
      if (nl == std::string::npos) nl = text.size();
      out += (i == n ? line : text.substr(pos, nl - pos)) + "\n";
      pos = nl + 1;
    }
    return scene_file("bad.txt", out);
  }

  TempDir tmp_;
  std::string small_;
  Scene small_scene_;
};

Image8 decode_png_or_fail(const std::string& bytes) {
  const DecodeResult d = decode_image(bytes, kMaxPixels);
  EXPECT_TRUE(d.image) << d.error;
  return d.image.value_or(Image8{});
}

TEST_F(Cli, png_of_the_right_size_equals_the_library_render) {
  const CliRun r = run(quote(small_) + " " + quote(path("out.png")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto png = read_file(path("out.png"));
  ASSERT_TRUE(png);
  const Image8 img = decode_png_or_fail(*png);
  EXPECT_EQ(img.width, 96);
  EXPECT_EQ(img.height, 54);
  EXPECT_TRUE(img.rgb == render_8bit(small_scene_).rgb);
}

TEST_F(Cli, ppm_is_binary_p6) {
  ASSERT_EQ(run(quote(small_) + " " + quote(path("out.ppm"))).exit_code, 0);
  const auto ppm = read_file(path("out.ppm"));
  ASSERT_TRUE(ppm);
  const std::string header = "P6\n96 54\n255\n";
  ASSERT_EQ(ppm->substr(0, header.size()), header);
  ASSERT_EQ(ppm->size(), header.size() + 96u * 54u * 3u);
  const Image8 expected = render_8bit(small_scene_);
  EXPECT_EQ(std::memcmp(ppm->data() + header.size(), expected.rgb.data(), expected.rgb.size()), 0);
}

TEST_F(Cli, pfm_rows_are_bottom_to_top_f32_top_to_bottom) {
  ASSERT_EQ(run(quote(small_) + " " + quote(path("out.pfm"))).exit_code, 0);
  ASSERT_EQ(run(quote(small_) + " " + quote(path("out.f32"))).exit_code, 0);
  const auto pfm = read_file(path("out.pfm"));
  const auto f32 = read_file(path("out.f32"));
  ASSERT_TRUE(pfm && f32);
  const std::size_t row = 96u * 3u * sizeof(float);
  ASSERT_EQ(f32->size(), 96u * 54u * 12u);
  const std::string header = "PF\n96 54\n-1.0\n";
  ASSERT_EQ(pfm->substr(0, header.size()), header);
  ASSERT_EQ(pfm->size(), header.size() + f32->size());
  const std::string_view pfm_rows = std::string_view(*pfm).substr(header.size());
  EXPECT_EQ(pfm_rows.substr(0, row), std::string_view(*f32).substr(f32->size() - row)) << "PFM first row";
  EXPECT_EQ(pfm_rows.substr(pfm_rows.size() - row), std::string_view(*f32).substr(0, row)) << "PFM last row";
  // And the floats are the library's.
  const HdrImage hdr = render_hdr(small_scene_);
  EXPECT_EQ(std::memcmp(f32->data(), hdr.rgb.data(), f32->size()), 0);
}

TEST_F(Cli, format_option_overrides_the_extension) {
  const CliRun r = run(quote(small_) + " " + quote(path("out.png")) + " --format ppm");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(path("out.png")).value_or("").substr(0, 3), "P6\n");
  // An extension it does not know needs --format.
  EXPECT_EQ(run(quote(small_) + " " + quote(path("out.bmp"))).exit_code, 1);
  ASSERT_EQ(run(quote(small_) + " " + quote(path("out.bmp")) + " --format pfm").exit_code, 0);
  EXPECT_EQ(read_file(path("out.bmp")).value_or("").substr(0, 3), "PF\n");
}

TEST_F(Cli, dash_reads_the_scene_from_stdin) {
  ASSERT_EQ(run(quote(small_) + " " + quote(path("file.png"))).exit_code, 0);
  const CliRun r = run("- " + quote(path("stdin.png")), small_);
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(read_file(path("stdin.png")), read_file(path("file.png")));
  // JSON on stdin is recognised by its content.
  const std::string json = scene_file("small.json.in", api::encode_json_scene(small_scene_).dump(1));
  const CliRun j = run("- " + quote(path("json.png")), json);
  ASSERT_EQ(j.exit_code, 0) << j.err;
  EXPECT_EQ(read_file(path("json.png")), read_file(path("file.png")));
}

TEST_F(Cli, dash_writes_the_image_to_stdout) {
  ASSERT_EQ(run(quote(small_) + " " + quote(path("file.ppm"))).exit_code, 0);
  const CliRun r = run(quote(small_) + " - --format ppm");
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, read_file(path("file.ppm")).value_or("x"));
}

TEST_F(Cli, bad_scenes_exit_2_naming_the_line) {
  struct Bad {
    int line;
    std::string text;
    std::string says;
  };
  const Bad cases[] = {
      {21, "CAMERA_POSITION 0 nan 2", "NaN"},
      {1, "DIMENSIONS 100000 100000", "exceeds the limit"},
      {2, "RAY_DEPTH 1000000000", "exceeds the limit"},
      {27, "NEW_PRIMITIVE x", ""},  // extra argument: only a warning...
  };
  for (const Bad& b : cases) {
    const std::string file = small_with_line(b.line, b.text);
    const CliRun r = run(quote(file) + " " + quote(path("out.png")));
    const std::string where = "line " + std::to_string(b.line) + ": ";
    if (b.says.empty()) {  // ...so it renders, and says where
      EXPECT_EQ(r.exit_code, 0) << r.err;
      EXPECT_NE(r.err.find("warning: " + where), std::string::npos) << r.err;
      continue;
    }
    EXPECT_EQ(r.exit_code, 2) << b.text << "\n" << r.err;
    EXPECT_NE(r.err.find("error: " + where), std::string::npos) << b.text << "\n" << r.err;
    EXPECT_NE(r.err.find(b.says), std::string::npos) << b.text << "\n" << r.err;
  }
}

TEST_F(Cli, bad_json_scene_exits_2_naming_the_pointer) {
  nlohmann::json j = api::encode_json_scene(small_scene_);
  j["objects"][0]["radii"][1] = "one";
  const std::string file = scene_file("bad.json", j.dump());
  const CliRun r = run(quote(file) + " " + quote(path("out.png")));
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("/objects/0/radii/1"), std::string::npos) << r.err;
  // A number the JSON parser itself refuses (it overflows a double) is still
  // a bad scene, not a crash.
  std::string text = api::encode_json_scene(small_scene_).dump();
  const std::string fov = "\"fov_x\":";
  const auto at = text.find(fov);
  ASSERT_NE(at, std::string::npos);
  text.insert(at + fov.size(), "1e400,\"ignored\":");
  const CliRun o = run(quote(scene_file("overflow.json", text)) + " " + quote(path("out.png")));
  EXPECT_EQ(o.exit_code, 2) << o.err;
  EXPECT_NE(o.err.find("/camera/fov_x: number overflow parsing '1e400'"), std::string::npos) << o.err;
}

TEST_F(Cli, strict_turns_a_warning_into_exit_2) {
  const std::string fail1 = (course_dir() / "fail1.txt").string();
  const CliRun lenient = run(quote(fail1) + " " + quote(path("out.png")));
  EXPECT_EQ(lenient.exit_code, 0) << lenient.err;
  EXPECT_NE(lenient.err.find("warning: line 3: unknown command 'LIGHT_DIR'"), std::string::npos) << lenient.err;
  const CliRun strict = run(quote(fail1) + " " + quote(path("strict.png")) + " --strict");
  EXPECT_EQ(strict.exit_code, 2);
  EXPECT_NE(strict.err.find("error: line 3: "), std::string::npos) << strict.err;
  EXPECT_NE(strict.err.find("error: line 8: "), std::string::npos) << strict.err;
}

TEST_F(Cli, other_failures_exit_1) {
  EXPECT_EQ(run(quote(path("missing.txt")) + " " + quote(path("out.png"))).exit_code, 1);
  const CliRun unknown = run(quote(small_) + " " + quote(path("out.png")) + " --fast");
  EXPECT_EQ(unknown.exit_code, 1);
  EXPECT_NE(unknown.err.find("unknown option '--fast'"), std::string::npos) << unknown.err;
  EXPECT_EQ(run("").exit_code, 1);
  EXPECT_EQ(run(quote(small_)).exit_code, 1);
  EXPECT_EQ(run(quote(small_) + " " + quote(path("out.png")) + " --format gif").exit_code, 1);
  EXPECT_EQ(run(quote(small_) + " " + quote(path("out.png")) + " --format").exit_code, 1);
  EXPECT_EQ(run(quote(small_) + " " + quote(path("out.png")) + " --threads -3").exit_code, 1);
  EXPECT_EQ(run(quote(small_) + " " + quote(path("out.png")) + " --threads many").exit_code, 1);
  EXPECT_EQ(run(quote(small_) + " " + quote(path("out.png")) + " --depth-limit-color grey").exit_code, 1);
  EXPECT_EQ(run(quote(small_) + " " + quote(path("out.png")) + " --integrator phong").exit_code, 1);
  EXPECT_EQ(run(quote(small_) + " " + quote(path("no-such-dir/out.png"))).exit_code, 1);
  EXPECT_EQ(run("--help").exit_code, 0);
}

// The output is checked before anything is read or rendered: a bad scene with
// an unwritable output exits 1 on the output, naming the system's reason.
TEST_F(Cli, an_unwritable_output_fails_before_the_render_with_the_reason) {
  const std::string bad_scene = small_with_line(1, "DIMENSIONS x 54");
  const CliRun r = run(quote(bad_scene) + " " + quote(path("no-such-dir/out.png")));
  EXPECT_EQ(r.exit_code, 1) << r.err;
  EXPECT_NE(r.err.find("cannot write '" + path("no-such-dir/out.png") + "': No such file or directory"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find("error: line 1"), std::string::npos) << "the scene was read: " << r.err;
  const CliRun missing = run(quote(path("missing.txt")) + " " + quote(path("out.png")));
  EXPECT_NE(missing.err.find("cannot read '" + path("missing.txt") + "': No such file or directory"),
            std::string::npos)
      << missing.err;
}

// Checking the output early neither clobbers an existing image nor leaves an
// empty file behind when the scene turns out bad.
TEST_F(Cli, a_failed_run_leaves_the_output_as_it_was) {
  const std::string bad_scene = small_with_line(1, "DIMENSIONS x 54");
  ASSERT_TRUE(write_file(path("old.png"), "old bytes"));
  EXPECT_EQ(run(quote(bad_scene) + " " + quote(path("old.png"))).exit_code, 2);
  EXPECT_EQ(read_file(path("old.png")).value_or(""), "old bytes");
  EXPECT_EQ(run(quote(bad_scene) + " " + quote(path("new.png"))).exit_code, 2);
  EXPECT_FALSE(std::filesystem::exists(path("new.png")));
  // and a good run replaces the old bytes entirely
  ASSERT_EQ(run(quote(small_) + " " + quote(path("old.png"))).exit_code, 0);
  EXPECT_EQ(decode_png_or_fail(read_file(path("old.png")).value_or("")).width, 96);
}

// rt-compare: --help is not a mistake, and a PFM compares as the PNG the
// renderer writes for it (tone-mapped the same way).
TEST_F(Cli, rt_compare_reads_pfm_and_helps) {
  const auto compare = [&](const std::string& args) {
    const std::string out = path("cmp.out"), err = path("cmp.err");
    const int status = std::system((quote(RT_COMPARE_BIN) + " " + args + " > " + quote(out) + " 2> " + quote(err)).c_str());
    return CliRun{WIFEXITED(status) ? WEXITSTATUS(status) : -1, read_file(out).value_or(""), read_file(err).value_or("")};
  };
  const CliRun help = compare("--help");
  EXPECT_EQ(help.exit_code, 0);
  EXPECT_NE(help.out.find("usage: rt-compare"), std::string::npos) << help.out;
  EXPECT_EQ(compare("").exit_code, 1);
  ASSERT_EQ(run(quote(small_) + " " + quote(path("a.pfm"))).exit_code, 0);
  ASSERT_EQ(run(quote(small_) + " " + quote(path("a.png"))).exit_code, 0);
  const CliRun same = compare(quote(path("a.pfm")) + " " + quote(path("a.png")) + " " + quote(path("d.png")));
  EXPECT_EQ(same.exit_code, 0) << same.err;
  EXPECT_EQ(same.out.rfind("exact=100.0000% ", 0), 0u) << same.out;
  EXPECT_TRUE(std::filesystem::exists(path("d.png")));
  const CliRun missing = compare(quote(path("nope.png")) + " " + quote(path("a.png")));
  EXPECT_EQ(missing.exit_code, 1);
  EXPECT_NE(missing.err.find("No such file or directory"), std::string::npos) << missing.err;
  ASSERT_TRUE(write_file(path("short.pfm"), "PF\n4 4\n-1.0\nabc"));
  const CliRun short_pfm = compare(quote(path("short.pfm")) + " " + quote(path("a.png")));
  EXPECT_EQ(short_pfm.exit_code, 1);
  EXPECT_NE(short_pfm.err.find("the header promises 192"), std::string::npos) << short_pfm.err;
}

TEST_F(Cli, rendering_options_reach_the_renderer) {
  // hw2_sample (RAY_DEPTH 5) is where the two depth-limit colours differ.
  const std::string scene_path = (course_dir() / "hw2_sample.txt").string();
  const auto scene = load_course_scene("hw2_sample");
  ASSERT_TRUE(scene);
  ASSERT_EQ(run(quote(scene_path) + " " + quote(path("black.png")) + " --depth-limit-color black --threads 3")
                .exit_code,
            0);
  const Image8 black = decode_png_or_fail(read_file(path("black.png")).value_or(""));
  EXPECT_TRUE(black.rgb == render_8bit(*scene, 2, DepthLimitColor::black).rgb);
  EXPECT_FALSE(black.rgb == render_8bit(*scene, 2, DepthLimitColor::background).rgb);

  ASSERT_EQ(run(quote(small_) + " " + quote(path("flat.png")) + " --integrator flat --threads 1").exit_code, 0);
  Scene flat = small_scene_;
  flat.integrator = Integrator::flat;
  const Image8 flat_img = decode_png_or_fail(read_file(path("flat.png")).value_or(""));
  EXPECT_TRUE(flat_img.rgb == render_8bit(flat).rgb);
}

// --variance FILE.pfm: the variance of the mean beside the image, the bytes
// of the library's render(..., &variance); refused for one sample a pixel.
TEST_F(Cli, variance_pfm_is_the_library_variance) {
  const CliRun r = run(quote(small_) + " " + quote(path("aa.png")) + " --samples 4 --seed 9 --variance " +
                       quote(path("aa.var.pfm")));
  ASSERT_EQ(r.exit_code, 0) << r.err;
  const auto pfm = read_file(path("aa.var.pfm"));
  ASSERT_TRUE(pfm);
  Scene s = small_scene_;
  s.samples = 4;
  RenderOptions o;
  o.seed = 9;
  HdrImage var;
  (void)render(s, o, {.variance = &var});
  ASSERT_EQ(var.width, 96);
  EXPECT_EQ(*pfm, encode_pfm(var));
  // Anti-aliased edges are where 4 samples of a Whitted pixel differ.
  EXPECT_TRUE(std::any_of(var.rgb.begin(), var.rgb.end(), [](float v) { return v > 1e-4f; }));

  const CliRun one = run(quote(small_) + " " + quote(path("one.png")) + " --variance " + quote(path("one.var.pfm")));
  EXPECT_EQ(one.exit_code, 1);
  EXPECT_NE(one.err.find("2 or more samples"), std::string::npos) << one.err;
  EXPECT_FALSE(std::filesystem::exists(path("one.var.pfm")));
}

}  // namespace
}  // namespace rt::test
