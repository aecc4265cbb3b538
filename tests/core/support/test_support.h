#pragma once
// Helpers shared by the core test files: data paths from the build, loading
// course scenes, rendering, field-by-field scene comparison and the directory
// failure artifacts go to.

#include <filesystem>
#include <fstream>
#include <iterator>
#include <optional>
#include <ostream>
#include <string>
#include <string_view>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>

#include "api/codecs/scene_decode.h"
#include "api/codecs/scene_text.h"
#include "core/image/image.h"
#include "core/render/render_options.h"
#include "core/render/renderer.h"
#include "core/scene/scene.h"

namespace rt::test {

inline std::filesystem::path data_dir() { return RT_TEST_DATA; }
inline std::filesystem::path course_dir() { return data_dir() / "course"; }

// The whole file, or nullopt when it cannot be opened.
inline std::optional<std::string> read_file(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return std::nullopt;
  return std::string(std::istreambuf_iterator<char>(in), {});
}

inline bool write_file(const std::filesystem::path& p, std::string_view bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  return static_cast<bool>(out);
}

// Every course scene (tests/data/course/<name>.txt).
inline const std::vector<std::string>& course_scene_names() {
  static const std::vector<std::string> names = {"practice1", "practice2", "scene-002", "scene-003",
                                                 "scene-004", "hw2_sample", "fail1"};
  return names;
}

inline std::string describe_errors(const api::SceneDecode& d) {
  std::string s;
  for (const auto& e : d.errors) s += api::describe(e) + "\n";
  return s;
}

// A course scene decoded leniently; a decode failure is reported as a test
// failure and gives nullopt, so callers ASSERT on the result.
inline std::optional<Scene> load_course_scene(const std::string& name) {
  const auto text = read_file(course_dir() / (name + ".txt"));
  if (!text) {
    ADD_FAILURE() << "cannot read course scene " << name;
    return std::nullopt;
  }
  api::SceneDecode d = api::decode_text_scene(*text);
  if (!d.ok()) {
    ADD_FAILURE() << name << " does not decode:\n" << describe_errors(d);
    return std::nullopt;
  }
  return std::move(d.scene);
}

inline HdrImage render_hdr(const Scene& scene, int threads = 2,
                           DepthLimitColor limit = DepthLimitColor::background) {
  RenderOptions o;
  o.threads = threads;
  o.depth_limit_color = limit;
  return render(scene, o);
}

inline Image8 render_8bit(const Scene& scene, int threads = 2,
                          DepthLimitColor limit = DepthLimitColor::background) {
  return to_8bit(render_hdr(scene, threads, limit), scene.integrator);
}

// "Suite.test" of the running test, '/' of parameterised names replaced so it
// is one directory name.
inline std::string current_test_name() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string s = info == nullptr ? std::string("no-test")
                                  : std::string(info->test_suite_name()) + "." + info->name();
  for (char& c : s) {
    if (c == '/') c = '.';
  }
  return s;
}

// RT_TEST_ARTIFACTS/<test name>/, created.
inline std::filesystem::path artifact_dir() {
  const std::filesystem::path dir = std::filesystem::path(RT_TEST_ARTIFACTS) / current_test_name();
  std::filesystem::create_directories(dir);
  return dir;
}

// A scratch directory for one test, removed by its destructor.
class TempDir {
 public:
  TempDir() {
    path_ = std::filesystem::temp_directory_path() /
            ("rt-core-tests-" + current_test_name() + "-" + std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  [[nodiscard]] const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

inline std::string str(const glm::vec3& v) {
  // Appended piece by piece: "(" + std::string trips GCC 12's -Wrestrict false positive.
  std::string s = "(";
  s += std::to_string(v.x);
  s += ", ";
  s += std::to_string(v.y);
  s += ", ";
  s += std::to_string(v.z);
  s += ")";
  return s;
}

// Exact float equality: both codecs promise to read back the very same floats.
inline void expect_vec3_eq(const glm::vec3& a, const glm::vec3& b, const std::string& what) {
  EXPECT_EQ(a.x, b.x) << what << ".x";
  EXPECT_EQ(a.y, b.y) << what << ".y";
  EXPECT_EQ(a.z, b.z) << what << ".z";
}

// Field by field, so a mismatch names the field that differs.
inline void expect_scenes_equal(const Scene& a, const Scene& b, const std::string& context = "") {
  const std::string c = context.empty() ? "" : context + ": ";
  EXPECT_EQ(a.width, b.width) << c << "width";
  EXPECT_EQ(a.height, b.height) << c << "height";
  expect_vec3_eq(a.background, b.background, c + "background");
  EXPECT_EQ(a.integrator, b.integrator) << c << "integrator";
  EXPECT_EQ(a.ray_depth, b.ray_depth) << c << "ray_depth";
  expect_vec3_eq(a.ambient, b.ambient, c + "ambient");
  expect_vec3_eq(a.camera.position, b.camera.position, c + "camera.position");
  expect_vec3_eq(a.camera.right, b.camera.right, c + "camera.right");
  expect_vec3_eq(a.camera.up, b.camera.up, c + "camera.up");
  expect_vec3_eq(a.camera.forward, b.camera.forward, c + "camera.forward");
  EXPECT_EQ(a.camera.fov_x, b.camera.fov_x) << c << "camera.fov_x";
  ASSERT_EQ(a.lights.size(), b.lights.size()) << c << "number of lights";
  for (std::size_t i = 0; i < a.lights.size(); ++i) {
    const Light& x = a.lights[i];
    const Light& y = b.lights[i];
    const std::string p = c + "lights[" + std::to_string(i) + "]";
    EXPECT_EQ(x.type, y.type) << p << ".type";
    expect_vec3_eq(x.intensity, y.intensity, p + ".intensity");
    if (x.type == LightType::directional) {
      expect_vec3_eq(x.direction, y.direction, p + ".direction");
    } else {
      expect_vec3_eq(x.position, y.position, p + ".position");
      expect_vec3_eq(x.attenuation, y.attenuation, p + ".attenuation");
    }
  }
  ASSERT_EQ(a.objects.size(), b.objects.size()) << c << "number of objects";
  for (std::size_t i = 0; i < a.objects.size(); ++i) {
    const Object& x = a.objects[i];
    const Object& y = b.objects[i];
    const std::string p = c + "objects[" + std::to_string(i) + "]";
    EXPECT_EQ(x.shape, y.shape) << p << ".shape";
    expect_vec3_eq(x.size, y.size, p + ".size");
    expect_vec3_eq(x.position, y.position, p + ".position");
    EXPECT_EQ(x.rotation.x, y.rotation.x) << p << ".rotation.x";
    EXPECT_EQ(x.rotation.y, y.rotation.y) << p << ".rotation.y";
    EXPECT_EQ(x.rotation.z, y.rotation.z) << p << ".rotation.z";
    EXPECT_EQ(x.rotation.w, y.rotation.w) << p << ".rotation.w";
    expect_vec3_eq(x.color, y.color, p + ".color");
    EXPECT_EQ(x.material, y.material) << p << ".material";
    EXPECT_EQ(x.ior, y.ior) << p << ".ior";
  }
}

}  // namespace rt::test
