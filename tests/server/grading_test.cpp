// Gradings, random scenes and FLIP over HTTP against the real rt-server.

#include <chrono>
#include <cmath>
#include <cstdio>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

#include "core/image/image_io.h"
#include "server_process.h"
#include "test_helpers.h"

namespace rt::test {
namespace {

using nlohmann::json;

class Grading : public ::testing::Test {
 protected:
  static void SetUpTestSuite() { server_ = std::make_unique<ServerProcess>(std::vector<std::string>{}, "grading_test"); }
  static void TearDownTestSuite() { server_.reset(); }
  httplib::Client cli() { return server_->client(); }

  std::string random_scene(int hw, int seed) {
    auto c = cli();
    auto r = c.Get(("/v1/scenes/random?homework=" + std::to_string(hw) + "&seed=" + std::to_string(seed)).c_str());
    EXPECT_TRUE(r && r->status == 200);
    return r ? r->body : "";
  }

  // Our own render of a scene, as a course program would write it.
  std::string render_png(const std::string& scene) {
    auto c = cli();
    auto r = c.Post("/v1/render", scene, "text/plain");
    EXPECT_TRUE(r && r->status == 200) << (r ? r->body : "no response");
    return r ? r->body : "";
  }

  json post_grading(const json& doc, int expect = 202) {
    auto c = cli();
    auto r = c.Post("/v1/gradings", doc.dump(), "application/json");
    EXPECT_TRUE(r);
    if (!r) return nullptr;
    EXPECT_EQ(r->status, expect) << r->body;
    if (expect == 202) {
      EXPECT_EQ(r->get_header_value("Location"), "/v1/gradings/" + json::parse(r->body)["id"].get<std::string>());
    }
    return json::parse(r->body, nullptr, false);
  }

  json wait_grading(const std::string& id) {
    auto c = cli();
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
    json j;
    while (std::chrono::steady_clock::now() < deadline) {
      auto r = c.Get(("/v1/gradings/" + id).c_str());
      if (!r || r->status != 200) return nullptr;
      j = json::parse(r->body);
      if (j["state"] == "succeeded") return j;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return j;
  }

  // Base64 written here, independent of the server's decoder.
  static std::string b64(const std::string& s) {
    static const char* a = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    std::string o;
    unsigned acc = 0;
    int bits = 0;
    for (unsigned char ch : s) {
      acc = (acc << 8) | ch;
      bits += 8;
      while (bits >= 6) o += a[(acc >> (bits -= 6)) & 63];
    }
    if (bits > 0) o += a[(acc << (6 - bits)) & 63];
    while (o.size() % 4) o += '=';
    return o;
  }

  static std::string darken(const std::string& png, double factor) {
    auto d = decode_image(png, 1 << 24);
    EXPECT_TRUE(d.image) << d.error;
    for (auto& v : d.image->rgb) v = static_cast<std::uint8_t>(std::lround(v * factor));
    return encode_png(*d.image);
  }

  static std::unique_ptr<ServerProcess> server_;
};
std::unique_ptr<ServerProcess> Grading::server_;

TEST_F(Grading, RandomSceneRouteGivesTheSameBytesAndItsVersion) {
  auto c = cli();
  auto a = c.Get("/v1/scenes/random?homework=2&seed=42");
  auto b = c.Get("/v1/scenes/random?homework=2&seed=42");
  ASSERT_TRUE(a && b);
  ASSERT_EQ(a->status, 200);
  EXPECT_EQ(a->body, b->body);
  EXPECT_EQ(a->get_header_value("Content-Type"), "text/plain; charset=utf-8");
  EXPECT_EQ(a->get_header_value("X-Scene-Generator-Version"), "1");
  EXPECT_EQ(a->body.rfind("# rt-random-scene v1 homework 2 seed 42\n", 0), 0u);
  for (const char* q : {"homework=4&seed=1", "homework=2", "homework=2&seed=-1", "seed=3", "homework=x&seed=1"}) {
    expect_problem(c.Get((std::string("/v1/scenes/random?") + q).c_str()), 400);
  }
}

TEST_F(Grading, FiveRandomHomeworkTwoScenesPassOurRendersAndFailThemDarkenedByFivePercent) {
  json good = {{"cases", json::array()}}, dark = {{"cases", json::array()}};
  for (int seed = 100; seed < 105; ++seed) {
    const std::string png = render_png(random_scene(2, seed));
    good["cases"].push_back({{"random", {{"homework", 2}, {"seed", seed}}}, {"image", b64(png)}});
    dark["cases"].push_back({{"random", {{"homework", 2}, {"seed", seed}}}, {"image", b64(darken(png, 0.95))}});
  }
  const json g = wait_grading(post_grading(good)["id"]);
  ASSERT_EQ(g["state"], "succeeded") << g.dump();
  EXPECT_EQ(g["passed"], true) << g.dump();
  EXPECT_EQ(g["score"], 1.0);
  ASSERT_EQ(g["cases"].size(), 5u);
  for (const auto& c : g["cases"]) {
    EXPECT_EQ(c["passed"], true) << c.dump();
    EXPECT_EQ(c["flip"], 0.0);
    EXPECT_EQ(c["mean_abs_diff"], 0.0);
    EXPECT_TRUE(c["reference"].get<std::string>().rfind("/v1/jobs/", 0) == 0);
  }

  const json d = wait_grading(post_grading(dark)["id"]);
  ASSERT_EQ(d["state"], "succeeded") << d.dump();
  EXPECT_EQ(d["passed"], false);
  EXPECT_EQ(d["score"], 0.0);
  std::size_t argmax = 0;
  for (std::size_t i = 0; i < 5; ++i) {
    const json& c = d["cases"][i];
    EXPECT_EQ(c["passed"], false) << c.dump();
    EXPECT_NE(c["reason"].get<std::string>().find("differ by more than 8"), std::string::npos) << c["reason"];
    EXPECT_GT(c["flip"].get<double>(), 0.0);
    EXPECT_GT(c["pixels_over"]["share"].get<double>(), 0.001);
    if (c["flip"].get<double>() > d["cases"][argmax]["flip"].get<double>()) argmax = i;
  }
  // The worst case is the failed one with the largest FLIP.
  EXPECT_EQ(d["worst"], argmax) << d.dump();

  // Its diff, FLIP map and candidate are PNGs; the reference is an ordinary job.
  auto c = cli();
  const std::string base = "/v1/gradings/" + d["id"].get<std::string>() + "/cases/" + std::to_string(argmax);
  for (const char* img : {"/diff.png", "/flip.png", "/candidate.png"}) {
    auto r = c.Get((base + img).c_str());
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 200) << img;
    EXPECT_EQ(r->get_header_value("Content-Type"), "image/png");
    EXPECT_TRUE(decode_image(r->body, 1 << 24).image) << img;
  }
  auto job = c.Get(d["cases"][argmax]["reference"].get<std::string>().c_str());
  ASSERT_TRUE(job);
  EXPECT_EQ(json::parse(job->body)["state"], "succeeded");
  expect_problem(c.Get(("/v1/gradings/" + d["id"].get<std::string>() + "/cases/9/diff.png").c_str()), 404);
  expect_problem(c.Get("/v1/gradings/gnope"), 404);
}

// Issue 14 item 6: a path-traced case is judged by the reference's noise.
// The candidate is the same scene rendered with another seed (as a correct
// program's render is: the same mean, other noise), which passes; the same
// render darkened by 5 % fails by its bias; SAMPLES 1 is not graded.
std::string path_scene(int samples) {
  return "DIMENSIONS 48 48\nSAMPLES " + std::to_string(samples) +
         "\nRAY_DEPTH 4\nBG_COLOR 0.1 0.1 0.1\nCAMERA_POSITION 0 1 4\nCAMERA_RIGHT 1 0 0\n"
         "CAMERA_UP 0 1 0\nCAMERA_FORWARD 0 0 -1\nCAMERA_FOV_X 1.2\n"
         "NEW_PRIMITIVE\nPLANE 0 1 0\nCOLOR 0.8 0.8 0.8\n"
         "NEW_PRIMITIVE\nELLIPSOID 0.5 0.5 0.5\nPOSITION 0 0.5 0\nCOLOR 0.9 0.3 0.3\n"
         "NEW_PRIMITIVE\nBOX 0.6 0.05 0.6\nPOSITION 0 2.5 0\nCOLOR 0 0 0\nEMISSION 4 4 4\n";
}

TEST_F(Grading, PathTracedCasesAreJudgedByTheReferenceNoise) {
  const std::string scene = path_scene(32);
  auto c = cli();
  auto other_seed = c.Post("/v1/render?seed=77", scene, "text/plain");
  ASSERT_TRUE(other_seed && other_seed->status == 200) << (other_seed ? other_seed->body : "no response");
  const std::string png = other_seed->body;
  const json doc = {{"cases",
                     {{{"scene", scene}, {"image", b64(png)}},
                      {{"scene", scene}, {"image", b64(darken(png, 0.95))}},
                      {{"scene", path_scene(1)}, {"image", b64(png)}}}}};
  const json g = wait_grading(post_grading(doc)["id"]);
  ASSERT_EQ(g["state"], "succeeded") << g.dump();
  const json& good = g["cases"][0];
  const json& dark = g["cases"][1];
  std::printf("[ info ] another seed: %s\n[ info ] darkened 5 %%: %s\n", good["noise"].dump().c_str(),
              dark["noise"].dump().c_str());
  EXPECT_EQ(good["passed"], true) << good.dump();
  EXPECT_EQ(good["graded_by"], "noise") << good.dump();
  EXPECT_EQ(good["reason"], "within the noise of the reference");
  // Another seed is not the same image: the per-pixel metrics see the noise.
  EXPECT_GT(good["mean_abs_diff"].get<double>(), 0.0);
  EXPECT_GT(good["noise"]["noise_block_mad"].get<double>(), 0.0);
  EXPECT_LE(good["noise"]["blocks_over"]["share"].get<double>(), 0.01);
  EXPECT_EQ(dark["passed"], false) << dark.dump();
  EXPECT_EQ(dark["graded_by"], "noise");
  EXPECT_LT(dark["noise"]["bias"][0].get<double>(), -1.5) << dark.dump();
  EXPECT_EQ(g["cases"][2]["state"], "not_graded");
  EXPECT_EQ(g["cases"][2]["passed"], nullptr);
  EXPECT_NE(g["cases"][2]["reason"].get<std::string>().find("one sample"), std::string::npos);
  EXPECT_EQ(g["policy"]["noise_k"], 4.0);
  EXPECT_EQ(g["policy"]["max_bias"], 1.5);
  EXPECT_EQ(g["score"], 0.5);
  EXPECT_EQ(g["worst"], 1);

  // A tighter policy (k = 0.1: the noise itself is "over") fails the good one.
  const json strict = wait_grading(post_grading({{"cases", {{{"scene", scene}, {"image", b64(png)}}}},
                                                 {"policy", {{"noise_k", 0.1}}}})["id"]);
  ASSERT_EQ(strict["state"], "succeeded") << strict.dump();
  EXPECT_EQ(strict["cases"][0]["passed"], false);
  EXPECT_NE(strict["cases"][0]["reason"].get<std::string>().find("standard deviations of the noise"), std::string::npos)
      << strict["cases"][0];
  post_grading({{"cases", {{{"scene", scene}, {"image", b64(png)}}}}, {"policy", {{"noise_k", 0}}}}, 400);
  post_grading({{"cases", {{{"scene", scene}, {"image", b64(png)}}}}, {"policy", {{"max_bias", 300}}}}, 400);
}

TEST_F(Grading, WrongSizeAndBadSceneFailTheirCasesNotTheGrading) {
  const std::string scene = small_scene(40, 30, 7);
  const std::string png = render_png(scene);
  const std::string wrong = render_png(small_scene(41, 30, 7));
  const json doc = {{"cases",
                     {{{"scene", scene}, {"image", b64(png)}},
                      {{"scene", "DIMENSIONS 40 30\nCAMERA_FOV_X 7\n"}, {"image", b64(png)}},
                      {{"scene", scene}, {"image", b64(wrong)}},
                      {{"scene", scene}, {"image", b64("not an image")}}}},
                    {"policy", {{"threshold", 4}}}};
  const json g = wait_grading(post_grading(doc)["id"]);
  ASSERT_EQ(g["state"], "succeeded") << g.dump();
  EXPECT_EQ(g["cases"][0]["passed"], true);
  EXPECT_EQ(g["cases"][1]["passed"], false);
  EXPECT_EQ(g["cases"][1]["reason"].get<std::string>().rfind("scene: line 2", 0), 0u) << g["cases"][1];
  EXPECT_EQ(g["cases"][2]["passed"], false);
  EXPECT_EQ(g["cases"][2]["reason"], "the candidate is 41x30 but the reference is 40x30");
  EXPECT_EQ(g["cases"][3]["passed"], false);
  EXPECT_EQ(g["cases"][3]["reason"].get<std::string>().rfind("candidate image:", 0), 0u) << g["cases"][3];
  EXPECT_EQ(g["passed"], false);
  EXPECT_EQ(g["score"], 0.25);
  EXPECT_EQ(g["policy"]["threshold"], 4);
  EXPECT_NE(g["worst"], 0);
}

TEST_F(Grading, MultipartPartsCarryScenesAndImagesAndEventsEndWithDone) {
  const std::string scene = small_scene(32, 24, 11);
  const std::string png = render_png(scene);
  httplib::MultipartFormDataItems items = {{"scene0", scene, "scene0.txt", "text/plain"},
                                           {"image0", png, "out0.png", "image/png"},
                                           {"scene1", scene, "scene1.txt", "text/plain"},
                                           {"image1", darken(png, 0.5), "out1.png", "image/png"},
                                           {"policy", R"({"max_flip": 0.2})", "", "application/json"}};
  auto c = cli();
  auto r = c.Post("/v1/gradings", items);
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  const std::string id = json::parse(r->body)["id"];
  std::string stream;
  auto sse = c.Get(("/v1/gradings/" + id + "/events").c_str(), [&](const char* data, std::size_t n) {
    stream.append(data, n);
    return stream.find("event: done") == std::string::npos;
  });
  ASSERT_NE(stream.find("event: done"), std::string::npos) << stream;
  const json g = wait_grading(id);
  EXPECT_EQ(g["cases"][0]["passed"], true);
  EXPECT_EQ(g["cases"][1]["passed"], false);
  EXPECT_EQ(g["worst"], 1);
  EXPECT_EQ(g["policy"]["max_flip"], 0.2);
}

TEST_F(Grading, MalformedGradingsAreProblemsNamingWhere) {
  auto c = cli();
  expect_problem(c.Post("/v1/gradings", "{", "application/json"), 400);
  expect_problem(c.Post("/v1/gradings", R"({"cases": []})", "application/json"), 400);
  auto r = c.Post("/v1/gradings", R"({"cases": [{"random": {"homework": 2, "seed": 1}}], "policy": {"max_flip": 3}})",
                  "application/json");
  expect_problem(r, 400);
  EXPECT_NE(r->body.find("/policy/max_flip"), std::string::npos) << r->body;
  r = c.Post("/v1/gradings", R"({"cases": [{"random": {"homework": 9, "seed": 1}}]})", "application/json");
  expect_problem(r, 400);
  EXPECT_NE(r->body.find("/cases/0/random/homework"), std::string::npos) << r->body;
  expect_problem(c.Post("/v1/gradings", R"({"cases": [{"scene": 5}]})", "application/json"), 400);
  expect_problem(c.Post("/v1/gradings", "cases", "text/plain"), 415);
  // A case without an image fails that case.
  const json g = wait_grading(post_grading({{"cases", {{{"random", {{"homework", 1}, {"seed", 3}}}}}}})["id"]);
  EXPECT_EQ(g["cases"][0]["reason"], "no candidate image");
}

TEST_F(Grading, CompareReturnsFlipAndItsMap) {
  const std::string scene = small_scene(32, 24, 12);
  auto c = cli();
  auto r = c.Post("/v1/jobs", scene, "text/plain");
  ASSERT_TRUE(r && r->status == 202);
  const std::string id = json::parse(r->body)["id"];
  ASSERT_EQ(wait_terminal(c, id)["state"], "succeeded");
  auto png = c.Get(("/v1/jobs/" + id + "/image.png").c_str());
  ASSERT_TRUE(png);
  expect_problem(c.Get(("/v1/jobs/" + id + "/flip.png").c_str()), 404);
  auto same = c.Post(("/v1/jobs/" + id + "/compare").c_str(), png->body, "image/png");
  ASSERT_TRUE(same && same->status == 200) << (same ? same->body : "");
  EXPECT_EQ(json::parse(same->body)["flip"], 0.0);
  auto other = c.Post(("/v1/jobs/" + id + "/compare").c_str(), darken(png->body, 0.5), "image/png");
  ASSERT_TRUE(other && other->status == 200);
  const json j = json::parse(other->body);
  EXPECT_GT(j["flip"].get<double>(), 0.05);
  EXPECT_LE(j["flip"].get<double>(), 1.0);
  auto map = c.Get(j["flip_map"].get<std::string>().c_str());
  ASSERT_TRUE(map);
  EXPECT_EQ(map->status, 200);
  EXPECT_TRUE(decode_image(map->body, 1 << 20).image);
}

}  // namespace
}  // namespace rt::test
