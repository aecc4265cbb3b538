// One test (at least) per row of API.md's tables, against the real rt-server
// on a loopback ephemeral port: status, headers and body.

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <set>

#include "core/image/image_io.h"
#include "server_process.h"
#include "test_helpers.h"

namespace rt::test {
namespace {

using nlohmann::json;

class Api : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    server_ = std::make_unique<ServerProcess>(std::vector<std::string>{"--web-dir", RT_WEB_DIR}, "api_test");
  }
  static void TearDownTestSuite() { server_.reset(); }

  httplib::Client cli() { return server_->client(); }

  // Submits a text scene and returns the 202 body.
  json submit(const std::string& scene, const std::string& query = "") {
    auto c = cli();
    auto r = c.Post(("/v1/jobs" + query).c_str(), scene, "text/plain");
    EXPECT_TRUE(r);
    if (!r) return nullptr;
    EXPECT_EQ(r->status, 202) << r->body;
    return json::parse(r->body);
  }

  json render_done(const std::string& scene, const std::string& query = "") {
    const json j = submit(scene, query);
    auto c = cli();
    return wait_terminal(c, j["id"]);
  }

  static std::unique_ptr<ServerProcess> server_;
};
std::unique_ptr<ServerProcess> Api::server_;

TEST_F(Api, PostJobAnswers202WithLocationAndStatus) {
  auto c = cli();
  auto r = c.Post("/v1/jobs", small_scene(32, 24, 1), "text/plain");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202);
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
  const json j = json::parse(r->body);
  EXPECT_EQ(r->get_header_value("Location"), "/v1/jobs/" + j["id"].get<std::string>());
  EXPECT_TRUE(j["state"] == "queued" || j["state"] == "running" || j["state"] == "succeeded");
  EXPECT_EQ(j["width"], 32);
  EXPECT_EQ(j["height"], 24);
  EXPECT_EQ(j["links"]["png"], "/v1/jobs/" + j["id"].get<std::string>() + "/image.png");
  EXPECT_TRUE(j["created_at"].is_string());
  EXPECT_EQ(j["key"].get<std::string>().size(), 64u);
}

TEST_F(Api, PostJobReturnsLenientWarningsWithLines) {
  // A '#' line is a comment, not a warning; FOO is the one warning, at its line.
  const std::string scene = "# a comment\n" + small_scene(16, 16, 2);
  const json j = submit(scene + "FOO 1 2\n");
  ASSERT_EQ(j["warnings"].size(), 1u) << j.dump();
  EXPECT_EQ(j["warnings"][0]["line"], static_cast<int>(std::count(scene.begin(), scene.end(), '\n')) + 1);
  EXPECT_NE(j["warnings"][0]["message"].get<std::string>().find("FOO"), std::string::npos);
}

TEST_F(Api, StrictTextSceneRejectsUnknownCommandWithItsLine) {
  auto c = cli();
  const std::string scene = small_scene(16, 16, 3);
  const int foo_line = static_cast<int>(std::count(scene.begin(), scene.end(), '\n')) + 1;
  auto r = c.Post("/v1/jobs?strict=true", scene + "FOO 1 2\n", "text/plain");
  expect_problem(r, 400);
  const json j = json::parse(r->body);
  ASSERT_FALSE(j["errors"].empty());
  EXPECT_EQ(j["errors"][0]["line"], foo_line);
}

TEST_F(Api, GetJobGivesStatusWithTimingsWhenDone) {
  const json done = render_done(small_scene(40, 30, 4));
  EXPECT_EQ(done["state"], "succeeded");
  EXPECT_EQ(done["progress"], 1.0);
  EXPECT_TRUE(done["started_at"].is_string());
  EXPECT_TRUE(done["finished_at"].is_string());
  EXPECT_GT(done["render_ms"].get<double>(), 0.0);
  EXPECT_GT(done["rays"].get<std::uint64_t>(), 40u * 30u);
  EXPECT_TRUE(done["error"].is_null());
}

TEST_F(Api, ListJobsNewestFirstWithLimitAndState) {
  const json a = render_done(small_scene(8, 8, 5));
  const json b = render_done(small_scene(8, 8, 6));
  auto c = cli();
  auto r = c.Get("/v1/jobs?limit=2");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  const json j = json::parse(r->body);
  ASSERT_EQ(j["jobs"].size(), 2u);
  EXPECT_EQ(j["jobs"][0]["id"], b["id"]);
  EXPECT_EQ(j["jobs"][1]["id"], a["id"]);
  auto s = json::parse(c.Get("/v1/jobs?state=succeeded&limit=1000")->body);
  for (const auto& job : s["jobs"]) EXPECT_EQ(job["state"], "succeeded");
  expect_problem(c.Get("/v1/jobs?limit=0"), 400);
  expect_problem(c.Get("/v1/jobs?state=bogus"), 400);
}

TEST_F(Api, DeleteFinishedJobDeletesItsResult) {
  const json done = render_done(small_scene(8, 8, 7));
  const std::string id = done["id"];
  auto c = cli();
  auto r = c.Delete(("/v1/jobs/" + id).c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(json::parse(r->body)["id"], id);
  expect_problem(c.Get(("/v1/jobs/" + id).c_str()), 410);
  expect_problem(c.Get(("/v1/jobs/" + id + "/image.png").c_str()), 410);
}

TEST_F(Api, PngIsByteIdenticalToRtRenderAndHasStrongEtag) {
  const std::string scene = data_file("course/practice1.txt");
  const json done = render_done(scene);
  ASSERT_EQ(done["state"], "succeeded");
  auto c = cli();
  auto r = c.Get(("/v1/jobs/" + done["id"].get<std::string>() + "/image.png").c_str());
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "image/png");
  const std::string etag = r->get_header_value("ETag");
  ASSERT_GE(etag.size(), 3u);
  EXPECT_EQ(etag.front(), '"');  // strong: no W/ prefix
  const std::string out = std::string(RT_TEST_ARTIFACTS) + "/api_practice1_cli.png";
  const std::string cmd = std::string(RT_RENDER_BIN) + " " + RT_TEST_DATA + "/course/practice1.txt " + out;
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_EQ(r->body, read_file(out));

  auto again = c.Get(("/v1/jobs/" + done["id"].get<std::string>() + "/image.png").c_str(),
                     httplib::Headers{{"If-None-Match", etag}});
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 304);
  EXPECT_TRUE(again->body.empty());
  auto other = c.Get(("/v1/jobs/" + done["id"].get<std::string>() + "/image.png").c_str(),
                     httplib::Headers{{"If-None-Match", "\"something-else\""}});
  EXPECT_EQ(other->status, 200);
}

TEST_F(Api, PpmPfmAndF32CarryTheSameImage) {
  const json done = render_done(small_scene(20, 10, 8));
  const std::string base = "/v1/jobs/" + done["id"].get<std::string>();
  auto c = cli();
  auto png = c.Get((base + "/image.png").c_str());
  auto ppm = c.Get((base + "/image.ppm").c_str());
  auto pfm = c.Get((base + "/image.pfm").c_str());
  auto f32 = c.Get((base + "/image.f32").c_str());
  ASSERT_TRUE(png && ppm && pfm && f32);
  EXPECT_EQ(ppm->get_header_value("Content-Type"), "image/x-portable-pixmap");
  EXPECT_EQ(pfm->get_header_value("Content-Type"), "image/x-portable-floatmap");
  EXPECT_EQ(f32->get_header_value("Content-Type"), "application/octet-stream");
  EXPECT_EQ(f32->get_header_value("X-Image-Width"), "20");
  EXPECT_EQ(f32->get_header_value("X-Image-Height"), "10");
  EXPECT_EQ(f32->get_header_value("X-Image-Channels"), "3");
  const std::string ppm_header = "P6\n20 10\n255\n";
  ASSERT_EQ(ppm->body.substr(0, ppm_header.size()), ppm_header);
  const auto decoded = rt::decode_image(png->body, 1 << 20);
  ASSERT_TRUE(decoded.image);
  EXPECT_EQ(ppm->body.substr(ppm_header.size()), std::string(decoded.image->rgb.begin(), decoded.image->rgb.end()));
  const std::string pfm_header = "PF\n20 10\n-1.0\n";
  ASSERT_EQ(pfm->body.substr(0, pfm_header.size()), pfm_header);
  ASSERT_EQ(f32->body.size(), 20u * 10u * 12u);
  // PFM rows run bottom to top, f32 rows top to bottom.
  const std::size_t row = 20 * 12;
  EXPECT_EQ(pfm->body.substr(pfm_header.size(), row), f32->body.substr(9 * row, row));
  EXPECT_NE(png->get_header_value("ETag"), ppm->get_header_value("ETag"));
}

TEST_F(Api, ImageOfUnfinishedJobIs409WithStateAndUnknownIs404) {
  RenderHold hold;  // the job stays unfinished until it is deleted, on any machine
  auto slow = ServerProcess(std::vector<std::string>{"--render-threads", "1"} + hold.args(), "api_409");
  auto c = slow.client();
  auto r = c.Post("/v1/jobs", small_scene(160, 120, 9, 8), "text/plain");
  ASSERT_EQ(r->status, 202);
  const std::string id = json::parse(r->body)["id"];
  auto img = c.Get(("/v1/jobs/" + id + "/image.png").c_str());
  expect_problem(img, 409);
  const std::string state = json::parse(img->body)["state"];
  EXPECT_TRUE(state == "queued" || state == "running") << state;
  expect_problem(c.Get("/v1/jobs/nosuchjob/image.png"), 404);
  expect_problem(c.Get("/v1/jobs/nosuchjob"), 404);
  c.Delete(("/v1/jobs/" + id).c_str());
}

TEST_F(Api, SyncRenderAnswersTheImage) {
  auto c = cli();
  auto r = c.Post("/v1/render?format=ppm", small_scene(16, 12, 10), "text/plain");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "image/x-portable-pixmap");
  EXPECT_EQ(r->body.substr(0, 3), "P6\n");
  EXPECT_FALSE(r->get_header_value("X-Job-Id").empty());
  auto png = c.Post("/v1/render", small_scene(16, 12, 10), "text/plain");
  EXPECT_EQ(png->get_header_value("Content-Type"), "image/png");
  expect_problem(c.Post("/v1/render?format=gif", small_scene(16, 12, 10), "text/plain"), 400);
}

// A synchronous render that does not finish in time goes on as a job: 202
// with Location and the job, as POST /v1/jobs answers (a 503 read like a
// shutdown).
TEST_F(Api, SyncRenderTimeoutAnswers202WithLocation) {
  RenderHold hold;  // the render cannot finish within the 50 ms, on any machine
  auto slow = ServerProcess(std::vector<std::string>{"--render-threads", "1"} + hold.args(), "api_sync_timeout");
  auto c = slow.client();
  auto r = c.Post("/v1/render?timeout_ms=50", small_scene(160, 120, 11, 8), "text/plain");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 202) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/json");
  const std::string loc = r->get_header_value("Location");
  ASSERT_EQ(loc.rfind("/v1/jobs/", 0), 0u) << loc;
  const json j = json::parse(r->body);
  EXPECT_EQ(loc, "/v1/jobs/" + j["id"].get<std::string>());
  EXPECT_TRUE(j["state"] == "queued" || j["state"] == "running") << j.dump();
  EXPECT_EQ(r->get_header_value("X-Job-Id"), j["id"]);
  EXPECT_EQ(c.Get(loc.c_str())->status, 200);
  c.Delete(loc.c_str());
}

// ?strict= takes the usual spellings of yes and no; anything else is a 400
// that names them.
TEST_F(Api, StrictTakesTheUsualSpellings) {
  const std::string scene = small_scene(8, 8, 21) + "FOO 1 2\n";
  auto c = cli();
  for (const char* yes : {"true", "1", "yes", "on", "YES", "True"}) {
    expect_problem(c.Post(("/v1/jobs?strict=" + std::string(yes)).c_str(), scene, "text/plain"), 400);
  }
  for (const char* no : {"false", "0", "no", "off", "No"}) {
    auto r = c.Post(("/v1/jobs?strict=" + std::string(no)).c_str(), scene, "text/plain");
    ASSERT_TRUE(r);
    EXPECT_EQ(r->status, 202) << no << " " << r->body;
  }
  auto bad = c.Post("/v1/jobs?strict=maybe", scene, "text/plain");
  expect_problem(bad, 400);
  const std::string detail = json::parse(bad->body)["detail"];
  for (const char* word : {"true/false", "yes/no", "on/off", "1/0", "'maybe'"}) {
    EXPECT_NE(detail.find(word), std::string::npos) << detail;
  }
}

// The gallery's thumbnail: longest side 256, aspect kept, an ETag, 409 before
// the job has succeeded and 404 for no job, like image.png.
TEST_F(Api, ThumbnailIsAtMost256PixelsWithEtag) {
  const json done = render_done(small_scene(640, 360, 22));
  ASSERT_EQ(done["state"], "succeeded");
  const std::string url = "/v1/jobs/" + done["id"].get<std::string>() + "/thumb.png";
  auto c = cli();
  auto r = c.Get(url.c_str());
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "image/png");
  const DecodeResult d = decode_image(r->body, 1 << 20);
  ASSERT_TRUE(d.image) << d.error;
  EXPECT_EQ(d.image->width, 256);
  EXPECT_EQ(d.image->height, 144);
  EXPECT_EQ(r->get_header_value("X-Image-Width"), "256");
  const std::string etag = r->get_header_value("ETag");
  ASSERT_FALSE(etag.empty());
  EXPECT_NE(etag, c.Get(("/v1/jobs/" + done["id"].get<std::string>() + "/image.png").c_str())->get_header_value("ETag"));
  EXPECT_EQ(c.Get(url.c_str(), httplib::Headers{{"If-None-Match", etag}})->status, 304);
  // A small render is its own thumbnail, at its size.
  const json tiny = render_done(small_scene(40, 30, 23));
  const auto t = decode_image(c.Get(("/v1/jobs/" + tiny["id"].get<std::string>() + "/thumb.png").c_str())->body, 1 << 20);
  ASSERT_TRUE(t.image);
  EXPECT_EQ(t.image->width, 40);
  expect_problem(c.Get("/v1/jobs/nosuchjob/thumb.png"), 404);
  RenderHold hold;  // unfinished until deleted
  auto slow = ServerProcess(std::vector<std::string>{"--render-threads", "1"} + hold.args(), "api_thumb_409");
  auto sc = slow.client();
  auto q = sc.Post("/v1/jobs", small_scene(160, 120, 24, 8), "text/plain");
  const std::string id = json::parse(q->body)["id"];
  expect_problem(sc.Get(("/v1/jobs/" + id + "/thumb.png").c_str()), 409);
  sc.Delete(("/v1/jobs/" + id).c_str());
}

// A problem's type is a URI reference that resolves: GET on it (relative to
// the server) is a short page naming the type; every type the API writes has one.
TEST_F(Api, ProblemTypesResolveToAPage) {
  auto c = cli();
  auto nf = c.Get("/v1/jobs/nosuchjob");
  expect_problem(nf, 404);
  const std::string type = json::parse(nf->body)["type"];
  auto page = c.Get(type.c_str());
  ASSERT_EQ(page->status, 200) << type;
  EXPECT_EQ(page->get_header_value("Content-Type"), "text/html; charset=utf-8");
  EXPECT_NE(page->body.find("<h1>Not found</h1>"), std::string::npos) << page->body;
  for (const char* slug : {"bad-request", "invalid-scene", "unauthorized", "not-found", "method-not-allowed",
                           "not-ready", "gone", "too-large", "unsupported-media-type", "unprocessable", "queue-full",
                           "internal", "unavailable", "cancelled", "render-time-limit"}) {
    EXPECT_EQ(c.Get(("/problems/" + std::string(slug)).c_str())->status, 200) << slug;
  }
  expect_problem(c.Get("/problems/no-such-type"), 404);
  EXPECT_EQ(c.Post("/problems/not-found", "", "text/plain")->status, 405);
}

TEST_F(Api, EventStreamSendsStateProgressAndDone) {
  // Held (RenderHold) until the stream has sent its first state, so the
  // stream sees the render's progress on any machine.
  RenderHold hold;
  auto slow = ServerProcess(std::vector<std::string>{"--render-threads", "1"} + hold.args(), "api_events");
  auto c = slow.client();
  auto r = c.Post("/v1/jobs", small_scene(1000, 750, 12, 8), "text/plain");
  const std::string id = json::parse(r->body)["id"];
  std::string stream;
  std::string content_type;
  auto res = c.Get(("/v1/jobs/" + id + "/events").c_str(), httplib::Headers{},
                   [&](const httplib::Response& resp) {
                     content_type = resp.get_header_value("Content-Type");
                     return true;
                   },
                   [&](const char* data, std::size_t len) {
                     stream.append(data, len);
                     if (stream.find("event: state\n") != std::string::npos) hold.release();
                     return true;
                   });
  ASSERT_TRUE(res);
  EXPECT_EQ(res->status, 200);
  EXPECT_EQ(content_type, "text/event-stream");
  EXPECT_NE(stream.find("event: state\n"), std::string::npos) << stream;
  EXPECT_NE(stream.find("event: progress\n"), std::string::npos) << stream.substr(0, 2000);
  const auto done = stream.find("event: done\n");
  ASSERT_NE(done, std::string::npos);
  EXPECT_NE(stream.find("\"state\":\"succeeded\"", done), std::string::npos);
  EXPECT_NE(stream.find("id: "), std::string::npos);

  // Resuming at the last id sends only the final word.
  const auto id_pos = stream.rfind("id: ");
  const std::string last_id = stream.substr(id_pos + 4, stream.find('\n', id_pos) - id_pos - 4);
  std::string resumed;
  c.Get(("/v1/jobs/" + id + "/events").c_str(), httplib::Headers{{"Last-Event-ID", last_id}},
        [&](const char* data, std::size_t len) {
          resumed.append(data, len);
          return true;
        });
  EXPECT_EQ(resumed.find("event: state"), std::string::npos) << resumed;
  EXPECT_NE(resumed.find("event: done"), std::string::npos) << resumed;
  expect_problem(c.Get("/v1/jobs/nosuchjob/events"), 404);
}

TEST_F(Api, EventStreamsPastTheCapAre503) {
  RenderHold hold;  // the job (and so its stream) stays open until deleted
  auto capped = ServerProcess(std::vector<std::string>{"--max-streams", "1", "--render-threads", "1"} + hold.args(),
                              "api_stream_cap");
  auto c = capped.client();
  auto r = c.Post("/v1/jobs", small_scene(160, 120, 13, 8), "text/plain");
  const std::string id = json::parse(r->body)["id"];
  std::atomic<bool> opened{false};
  std::thread holder([&] {
    auto h = capped.client();
    h.Get(("/v1/jobs/" + id + "/events").c_str(), [&](const char*, std::size_t) {
      opened = true;
      return true;
    });
  });
  for (int i = 0; i < 6000 && !opened; ++i) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (!opened) {
    c.Delete(("/v1/jobs/" + id).c_str());
    holder.join();
    FAIL() << "the first stream never opened";
  }
  expect_problem(c.Get(("/v1/jobs/" + id + "/events").c_str()), 503);
  EXPECT_EQ(c.Get("/healthz")->status, 200);  // streams do not starve ordinary requests
  c.Delete(("/v1/jobs/" + id).c_str());       // ends the job, and with it the open stream
  holder.join();
}

TEST_F(Api, CompareGivesMetricsAndDiff) {
  const std::string scene = data_file("course/practice1.txt");
  const json done = render_done(scene);
  const std::string base = "/v1/jobs/" + done["id"].get<std::string>();
  auto c = cli();
  auto r = c.Post((base + "/compare").c_str(), data_file("course/practice1.png"), "image/png");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  const json j = json::parse(r->body);
  EXPECT_EQ(j["mean_abs_diff"], 0.0);
  EXPECT_EQ(j["max_abs_diff"], 0);
  EXPECT_EQ(j["rmse"], 0.0);
  EXPECT_TRUE(j["psnr_db"].is_null());
  EXPECT_EQ(j["pixels_over"]["threshold"], 8);
  EXPECT_EQ(j["pixels_over"]["count"], 0);
  EXPECT_EQ(j["diff"], base + "/diff.png");
  auto diff = c.Get((base + "/diff.png").c_str());
  EXPECT_EQ(diff->status, 200);
  EXPECT_EQ(diff->get_header_value("Content-Type"), "image/png");

  // A different reference: the metrics see it, with the threshold asked for.
  auto ref = rt::decode_image(data_file("course/practice1.png"), 1 << 20);
  ASSERT_TRUE(ref.image);
  for (int i = 0; i < 100; ++i) ref.image->rgb[static_cast<std::size_t>(i) * 3 * 641] ^= 0x40;
  auto other = c.Post((base + "/compare?threshold=0").c_str(), rt::encode_png(*ref.image), "image/png");
  ASSERT_TRUE(other);
  ASSERT_EQ(other->status, 200) << other->body;
  const json o = json::parse(other->body);
  EXPECT_GT(o["mean_abs_diff"].get<double>(), 0.0);
  EXPECT_EQ(o["pixels_over"]["threshold"], 0);
  EXPECT_EQ(o["pixels_over"]["count"].get<int>(), 100);
  EXPECT_EQ(o["max_abs_diff"], 64);
}

TEST_F(Api, CompareSizeMismatchIs422NamingBothSizes) {
  const json done = render_done(small_scene(16, 16, 14));
  auto c = cli();
  auto r = c.Post(("/v1/jobs/" + done["id"].get<std::string>() + "/compare").c_str(),
                  data_file("course/practice1.png"), "image/png");
  expect_problem(r, 422);
  const std::string detail = json::parse(r->body)["detail"];
  EXPECT_NE(detail.find("640x480"), std::string::npos) << detail;
  EXPECT_NE(detail.find("16x16"), std::string::npos) << detail;
  expect_problem(c.Post(("/v1/jobs/" + done["id"].get<std::string>() + "/compare").c_str(), "not an image", "image/png"), 400);
  expect_problem(c.Get("/v1/jobs/nosuchjob/diff.png"), 404);
}

TEST_F(Api, SceneSchemaIsServed) {
  auto c = cli();
  auto r = c.Get("/v1/scene.schema.json");
  ASSERT_TRUE(r);
  EXPECT_EQ(r->status, 200);
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/schema+json");
  EXPECT_TRUE(json::parse(r->body).is_object());
  auto o = c.Get("/v1/openapi.json");
  EXPECT_EQ(o->status, 200);
  EXPECT_EQ(json::parse(o->body)["openapi"].get<std::string>().substr(0, 3), "3.1");
}

TEST_F(Api, InvalidJsonAndInvalidScenesAre400WithPointers) {
  auto c = cli();
  auto bad = c.Post("/v1/jobs", "{\"width\": ", "application/json");
  expect_problem(bad, 400);
  const std::string scene = R"({"width": 8, "height": 8,
    "camera": {"position": [0,0,0], "right": [1,0,0], "up": [0,1,0], "forward": [0,0,-1], "fov_x": 1.5},
    "objects": [{"type": "ellipsoid", "radii": [1, -1, 1]}]})";
  auto r = c.Post("/v1/jobs", scene, "application/json");
  expect_problem(r, 400);
  const json j = json::parse(r->body);
  ASSERT_FALSE(j["errors"].empty());
  EXPECT_EQ(j["errors"][0]["path"], "/objects/0/radii/1");
  auto text = c.Post("/v1/jobs", "DIMENSIONS 8 8\nBG_COLOR nan 0 0\n", "text/plain");
  expect_problem(text, 400);
  EXPECT_EQ(json::parse(text->body)["errors"][0]["line"], 2);
}

TEST_F(Api, UnknownPathIs404AndWrongMethodIs405WithAllow) {
  auto c = cli();
  expect_problem(c.Get("/v1/nothing-here"), 404);
  auto r = c.Put("/v1/jobs", "x", "text/plain");
  expect_problem(r, 405);
  EXPECT_EQ(r->get_header_value("Allow"), "GET,POST,HEAD,OPTIONS");
  expect_problem(c.Get("/v1/render"), 405);
  expect_problem(c.Delete("/v1/jobs"), 405);
  expect_problem(c.Post("/v1/jobs/abc", "", "text/plain"), 405);
}

TEST_F(Api, OversizedBodyAndSceneOverLimitsAre413) {
  auto small = ServerProcess({"--max-body-bytes", "1000", "--max-pixels", "10000"}, "api_413");
  auto c = small.client();
  expect_problem(c.Post("/v1/jobs", std::string(5000, ' '), "text/plain"), 413);
  auto r = c.Post("/v1/jobs", "DIMENSIONS 101 100\n", "text/plain");
  expect_problem(r, 413);
  EXPECT_EQ(json::parse(r->body)["errors"][0]["line"], 1);
  expect_problem(c.Post("/v1/jobs", "DIMENSIONS 100000 100000\n", "text/plain"), 413);
  expect_problem(c.Post("/v1/jobs", "DIMENSIONS 8 8\nRAY_DEPTH 1000000000\n", "text/plain"), 413);
  EXPECT_EQ(c.Get("/healthz")->status, 200);
}

TEST_F(Api, UnsupportedContentTypeIs415) {
  auto c = cli();
  expect_problem(c.Post("/v1/jobs", small_scene(), "application/xml"), 415);
  expect_problem(c.Post("/v1/jobs", small_scene(), "image/png"), 415);
}

TEST_F(Api, FullQueueIs429WithRetryAfter) {
  // One job held running (RenderHold) and one queued fill the queue on any machine.
  RenderHold hold;
  auto tight = ServerProcess(std::vector<std::string>{"--queue-capacity", "1", "--render-workers", "1",
                                                      "--render-threads", "1"} +
                                 hold.args(),
                             "api_429");
  auto c = tight.client();
  auto first = c.Post("/v1/jobs", small_scene(120, 90, 99, 8), "text/plain");
  ASSERT_EQ(first->status, 202);
  std::vector<std::string> ids{json::parse(first->body)["id"]};
  ASSERT_TRUE(wait_state(c, ids[0], "running"));
  int refused = 0;
  for (int i = 0; i < 3; ++i) {
    auto r = c.Post("/v1/jobs", small_scene(120, 90, 100 + i, 8), "text/plain");
    ASSERT_TRUE(r);
    if (r->status == 202) {
      ids.push_back(json::parse(r->body)["id"]);
    } else {
      expect_problem(r, 429);
      EXPECT_FALSE(r->get_header_value("Retry-After").empty());
      ++refused;
    }
  }
  EXPECT_EQ(refused, 2);  // one running, one queued: the queue of one is full
  EXPECT_EQ(c.Get("/readyz")->status, 503);  // queue full: not ready
  for (const auto& id : ids) c.Delete(("/v1/jobs/" + id).c_str());
}

TEST_F(Api, HealthReadyMetricsAndFrontend) {
  auto c = cli();
  auto h = c.Get("/healthz");
  EXPECT_EQ(h->status, 200);
  EXPECT_EQ(json::parse(h->body)["status"], "ok");
  auto ready = c.Get("/readyz");
  EXPECT_EQ(ready->status, 200);
  // Requests are counted once their response is written, so /healthz may
  // show up a moment after its answer: look again for up to a second.
  auto m = c.Get("/metrics");
  for (int i = 0; i < 50 && m && m->body.find("route=\"/healthz\"") == std::string::npos; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    m = c.Get("/metrics");
  }
  EXPECT_EQ(m->status, 200);
  EXPECT_EQ(m->get_header_value("Content-Type").rfind("text/plain", 0), 0u);
  for (const char* name : {"rt_jobs{state=\"succeeded\"}", "rt_queue_depth", "rt_render_seconds_bucket{le=\"+Inf\"}",
                           "rt_rays_traced_total", "rt_http_requests_total{route=\"/healthz\",method=\"GET\",code=\"200\"}"}) {
    EXPECT_NE(m->body.find(name), std::string::npos) << name;
  }
  auto page = c.Get("/");
  EXPECT_EQ(page->status, 200);
  EXPECT_EQ(page->get_header_value("Content-Type").rfind("text/html", 0), 0u);
  auto ex = c.Get("/v1/examples");
  ASSERT_EQ(ex->status, 200);
  bool has_practice2 = false;
  const json examples = json::parse(ex->body);
  for (const auto& e : examples["examples"]) has_practice2 = has_practice2 || e["name"] == "practice2.txt";
  EXPECT_TRUE(has_practice2);
  EXPECT_EQ(c.Get("/v1/examples/practice2.txt")->body, data_file("course/practice2.txt"));
  expect_problem(c.Get("/v1/examples/nothing.txt"), 404);
}

TEST_F(Api, StaticFilesRefusePathTraversal) {
  auto c = cli();
  for (const char* p : {"/../../etc/passwd", "/%2e%2e/%2e%2e/etc/passwd", "/..%2f..%2fetc%2fpasswd", "/v1/examples/..%2f..%2fCMakeLists.txt"}) {
    auto r = c.Get(p);
    ASSERT_TRUE(r) << p;
    EXPECT_TRUE(r->status == 404 || r->status == 400) << p << " -> " << r->status;
    EXPECT_EQ(r->body.find("root:"), std::string::npos) << p;
  }
}

TEST_F(Api, BearerTokenGuardsV1ButNotHealth) {
  auto locked = ServerProcess({"--token", "s3cret"}, "api_auth");
  auto c = locked.client();
  auto r = c.Post("/v1/jobs", small_scene(8, 8, 15), "text/plain");
  expect_problem(r, 401);
  EXPECT_FALSE(r->get_header_value("WWW-Authenticate").empty());
  expect_problem(c.Get("/v1/jobs", httplib::Headers{{"Authorization", "Bearer wrong"}}), 401);
  EXPECT_EQ(c.Get("/healthz")->status, 200);
  EXPECT_EQ(c.Get("/readyz")->status, 200);
  auto ok = c.Post("/v1/jobs", httplib::Headers{{"Authorization", "Bearer s3cret"}}, small_scene(8, 8, 15), "text/plain");
  EXPECT_EQ(ok->status, 202);
  // Nothing was rendered for the refused requests: exactly one job exists.
  auto list = c.Get("/v1/jobs", httplib::Headers{{"Authorization", "Bearer s3cret"}});
  EXPECT_EQ(json::parse(list->body)["jobs"].size(), 1u);
}

TEST_F(Api, TextAndJsonOfTheSameSceneGiveIdenticalBytes) {
  auto c = cli();
  auto text = render_done(data_file("course/practice1.txt"));
  const std::string json_scene = R"({"width": 640, "height": 480, "background": [0, 0, 0.5], "integrator": "flat",
    "camera": {"position": [0, 1.5, 0], "right": [1, 0, 0], "up": [0, 1, 0], "forward": [0, 0, -1], "fov_x": 1.5708},
    "objects": [
      {"type": "ellipsoid", "radii": [2, 2, 2], "position": [-1, 1, -5], "color": [1, 0, 0]},
      {"type": "plane", "normal": [0, 1, 0], "color": [0, 1, 0]},
      {"type": "box", "half_size": [0.5, 0.5, 0.5], "position": [1.5, 2.5, -3],
       "rotation": [0.31246, 0.15623, 0.15623, 0.92388], "color": [1, 1, 0]}]})";
  auto r = c.Post("/v1/jobs", json_scene, "application/json");
  ASSERT_EQ(r->status, 202) << r->body;
  const json j = wait_terminal(c, json::parse(r->body)["id"]);
  EXPECT_EQ(j["key"], text["key"]);  // the same canonical scene
  auto a = c.Get(("/v1/jobs/" + text["id"].get<std::string>() + "/image.png").c_str());
  auto b = c.Get(("/v1/jobs/" + j["id"].get<std::string>() + "/image.png").c_str());
  EXPECT_EQ(a->body, b->body);
}

TEST_F(Api, IdenticalSubmissionsShareOneRender) {
  auto c = cli();
  auto metric = [&](const std::string& name) {
    const std::string body = c.Get("/metrics")->body;
    const auto p = body.find("\n" + name + " ");
    return p == std::string::npos ? -1.0 : std::stod(body.substr(p + name.size() + 2));
  };
  const double renders_before = metric("rt_renders_total");
  const double shared_before = metric("rt_jobs_shared_total");
  const std::string scene = small_scene(300, 200, 16, 6);
  const json a = submit(scene);
  const json b = submit(scene);
  EXPECT_NE(a["id"], b["id"]);  // each submission its own job id ...
  EXPECT_EQ(a["key"], b["key"]);  // ... over one render
  EXPECT_FALSE(a["shared"].get<bool>());
  EXPECT_TRUE(b["shared"].get<bool>());
  const json da = wait_terminal(c, a["id"]);
  const json db = wait_terminal(c, b["id"]);
  EXPECT_EQ(da["state"], "succeeded");
  EXPECT_EQ(db["state"], "succeeded");
  EXPECT_EQ(metric("rt_renders_total"), renders_before + 1);
  EXPECT_EQ(metric("rt_jobs_shared_total"), shared_before + 1);
  // A third submission after it finished joins the retained result.
  const json cjob = submit(scene);
  EXPECT_TRUE(cjob["shared"].get<bool>());
  EXPECT_EQ(cjob["state"], "succeeded");
}

// The issue's bug: the first of two jobs sharing a render is cancelled while
// queued; after the render finishes for the second, the cancelled one still
// shows what it showed when it was cancelled (progress 0, no start, no rays,
// its cancel time), and the second succeeds.
TEST_F(Api, ACancelledJobsStatusStaysAsItWasWhenItSharedARender) {
  RenderHold hold;
  auto one = ServerProcess(std::vector<std::string>{"--render-workers", "1", "--render-threads", "1"} + hold.args(),
                           "api_cancel_shared");
  auto c = one.client();
  // A render in front, held (RenderHold), keeps the shared one queued while it is cancelled.
  auto front = c.Post("/v1/jobs", small_scene(80, 60, 31, 8), "text/plain");
  ASSERT_EQ(front->status, 202);
  ASSERT_TRUE(wait_state(c, json::parse(front->body)["id"], "running"));
  const std::string scene = small_scene(200, 150, 32, 4);
  auto ra = c.Post("/v1/jobs", scene, "text/plain");
  auto rb = c.Post("/v1/jobs", scene, "text/plain");
  const json a = json::parse(ra->body), b = json::parse(rb->body);
  ASSERT_TRUE(b["shared"].get<bool>());
  auto del = c.Delete(("/v1/jobs/" + a["id"].get<std::string>()).c_str());
  ASSERT_EQ(del->status, 200);
  const json at_cancel = json::parse(del->body);
  ASSERT_EQ(at_cancel["state"], "cancelled");
  EXPECT_EQ(at_cancel["progress"], 0.0);
  EXPECT_TRUE(at_cancel["started_at"].is_null());
  hold.release();
  const json done = wait_terminal(c, b["id"]);
  ASSERT_EQ(done["state"], "succeeded");
  ASSERT_EQ(done["progress"], 1.0);
  const json later = json::parse(c.Get(("/v1/jobs/" + a["id"].get<std::string>()).c_str())->body);
  for (const char* k : {"state", "progress", "started_at", "finished_at", "render_ms", "rays", "error"}) {
    EXPECT_EQ(later[k], at_cancel[k]) << k << ": at cancel " << at_cancel.dump() << "\nlater " << later.dump();
  }
  // The list shows the same frozen status.
  const json list = json::parse(c.Get("/v1/jobs?state=cancelled")->body);
  ASSERT_EQ(list["jobs"].size(), 1u);
  EXPECT_EQ(list["jobs"][0]["progress"], 0.0);
  expect_problem(c.Get(("/v1/jobs/" + a["id"].get<std::string>() + "/image.png").c_str()), 409);
  c.Delete(("/v1/jobs/" + json::parse(front->body)["id"].get<std::string>()).c_str());
}

TEST_F(Api, EvictedResultsAnswer410) {
  auto small = ServerProcess({"--retain-results", "2"}, "api_evict");
  auto c = small.client();
  std::vector<std::string> ids;
  for (int i = 0; i < 3; ++i) {
    auto r = c.Post("/v1/jobs", small_scene(8, 8, 200 + i), "text/plain");
    ids.push_back(json::parse(r->body)["id"]);
    wait_terminal(c, ids.back());
  }
  expect_problem(c.Get(("/v1/jobs/" + ids[0]).c_str()), 410);
  expect_problem(c.Get(("/v1/jobs/" + ids[0] + "/image.png").c_str()), 410);
  EXPECT_EQ(c.Get(("/v1/jobs/" + ids[2] + "/image.png").c_str())->status, 200);
}

}  // namespace
}  // namespace rt::test
