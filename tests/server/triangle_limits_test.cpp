// Triangles over HTTP (issue 11 items 2, 3, 5): --max-triangles and
// RT_MAX_TRIANGLES refuse scenes past them with 413 naming the line or
// pointer, mesh errors are 400 at their JSON Pointer, and a 200k-TRIANGLE
// course scene (~27 MB) is read to its end under the default limits.

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server_process.h"
#include "test_helpers.h"

namespace rt::test {
namespace {

using nlohmann::json;

const std::string kCamera =
    "CAMERA_POSITION 0 2 0\nCAMERA_RIGHT 1 0 0\nCAMERA_UP 0 1 0\nCAMERA_FORWARD 0 0 -1\n";

std::string triangles_text(int n, bool with_fov = true) {
  std::string t = "DIMENSIONS 16 12\nSAMPLES 1\n" + kCamera + (with_fov ? "CAMERA_FOV_X 1.5\n" : "");
  t.reserve(t.size() + static_cast<std::size_t>(n) * 140);
  std::uint32_t state = 7;
  char buf[32];
  for (int i = 0; i < n; ++i) {
    t += "NEW_PRIMITIVE\nTRIANGLE";
    for (int k = 0; k < 9; ++k) {
      state = state * 1664525u + 1013904223u;
      std::snprintf(buf, sizeof buf, " %.6g", (state >> 8) * (8.0 / 16777216.0) - 4.0);
      t += buf;
    }
    t += "\nPOSITION 0 0 -6\nCOLOR 0.5 0.5 1\n";
  }
  return t;
}

json mesh_scene(int triangles) {
  json positions = json::array(), indices = json::array();
  for (int i = 0; i < triangles; ++i) {
    for (const double v : {0.0 + i, 0.0, -5.0, 1.0 + i, 0.0, -5.0, 0.0 + i, 1.0, -5.0}) positions.push_back(v);
    for (int k = 0; k < 3; ++k) indices.push_back(3 * i + k);
  }
  return {{"width", 16},
          {"height", 12},
          {"camera",
           {{"position", {0, 0, 0}}, {"right", {1, 0, 0}}, {"up", {0, 1, 0}}, {"forward", {0, 0, -1}},
            {"fov_x", 1.5}}},
          {"objects", {{{"type", "mesh"}, {"positions", positions}, {"indices", indices}}}}};
}

TEST(TriangleLimits, OverMaxTrianglesIs413NamingTheLineOrPointer) {
  ServerProcess server({"--max-triangles", "2"}, "triangles_413");
  auto c = server.client();
  auto r = c.Post("/v1/jobs", triangles_text(3), "text/plain");
  expect_problem(r, 413);
  const json tj = json::parse(r->body);
  EXPECT_EQ(tj["errors"][0]["line"], 8 + 4 * 2) << r->body;  // the third NEW_PRIMITIVE
  EXPECT_NE(tj["errors"][0]["message"].get<std::string>().find("more than 2 triangles"), std::string::npos);

  r = c.Post("/v1/jobs", mesh_scene(3).dump(), "application/json");
  expect_problem(r, 413);
  EXPECT_EQ(json::parse(r->body)["errors"][0]["path"], "/objects/0/indices/6") << r->body;

  // One mesh placed twice counts twice.
  json shared = mesh_scene(2);
  shared["meshes"] = {{{"positions", shared["objects"][0]["positions"]}, {"indices", shared["objects"][0]["indices"]}}};
  shared["objects"] = {{{"type", "mesh"}, {"mesh", 0}}, {{"type", "mesh"}, {"mesh", 0}, {"position", {0, 0, -1}}}};
  r = c.Post("/v1/render", shared.dump(), "application/json");
  expect_problem(r, 413);
  EXPECT_EQ(json::parse(r->body)["errors"][0]["path"], "/objects/1/mesh") << r->body;
  EXPECT_EQ(c.Get("/healthz")->status, 200);
}

TEST(TriangleLimits, EnvironmentVariableSetsTheLimit) {
  ::setenv("RT_MAX_TRIANGLES", "1", 1);
  ServerProcess server({}, "triangles_env");
  ::unsetenv("RT_MAX_TRIANGLES");
  auto c = server.client();
  expect_problem(c.Post("/v1/jobs", triangles_text(2), "text/plain"), 413);
}

TEST(TriangleLimits, MeshErrorsAre400AtTheirPointer) {
  ServerProcess server({}, "triangles_400");
  auto c = server.client();
  json j = mesh_scene(2);
  j["objects"][0]["indices"][4] = 17;
  auto r = c.Post("/v1/jobs", j.dump(), "application/json");
  expect_problem(r, 400);
  const json body = json::parse(r->body);
  EXPECT_EQ(body["errors"][0]["path"], "/objects/0/indices/4") << r->body;
  EXPECT_NE(body["errors"][0]["message"].get<std::string>().find("out of range"), std::string::npos);
  // Zero area: lenient text warns and drops it, strict refuses it at its line.
  const std::string flat = "DIMENSIONS 16 12\nSAMPLES 1\n" + kCamera + "CAMERA_FOV_X 1.5\nNEW_PRIMITIVE\nTRIANGLE 0 0 0 1 1 1 2 2 2\n";
  r = c.Post("/v1/jobs?strict=true", flat, "text/plain");
  expect_problem(r, 400);
  EXPECT_EQ(json::parse(r->body)["errors"][0]["line"], 9) << r->body;
}

// The body and triangle limits let a 200k-TRIANGLE scene through: without
// its CAMERA_FOV_X it is read to the end and refused for that alone (400,
// a scene-wide error), which also keeps this test from rendering it.
TEST(TriangleLimits, TwoHundredThousandTrianglesAreReadUnderTheDefaultLimits) {
  ServerProcess server({}, "triangles_200k");
  auto c = server.client();
  const std::string text = triangles_text(200000, false);
  ASSERT_GT(text.size(), 16u << 20);  // over the old 16 MiB default body limit
  const auto t0 = std::chrono::steady_clock::now();
  auto r = c.Post("/v1/jobs", text, "text/plain");
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(std::chrono::steady_clock::now() - t0).count();
  expect_problem(r, 400);
  const json body = json::parse(r->body);
  ASSERT_EQ(body["errors"].size(), 1u) << r->body;
  EXPECT_NE(body["errors"][0]["message"].get<std::string>().find("no CAMERA_FOV_X"), std::string::npos) << r->body;
  std::printf("200k TRIANGLE primitives (%zu bytes) posted and decoded in %lld ms\n", text.size(),
              static_cast<long long>(ms));
  EXPECT_EQ(c.Get("/healthz")->status, 200);
}

}  // namespace
}  // namespace rt::test
