// Samples per pixel and progressive jobs over HTTP (issue 12): the `samples`
// and `seed` query options, the status fields of the passes, preview.png and
// the SSE `preview` events, against the real rt-server.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "core/image/image_io.h"
#include "server_process.h"
#include "test_helpers.h"

namespace rt::test {
namespace {

using nlohmann::json;

json submit(httplib::Client& c, const std::string& scene, const std::string& query = "") {
  auto r = c.Post(("/v1/jobs" + query).c_str(), scene, "text/plain");
  EXPECT_TRUE(r);
  if (!r) return nullptr;
  EXPECT_EQ(r->status, 202) << r->body;
  return json::parse(r->body, nullptr, false);
}

std::string get_bytes(httplib::Client& c, const std::string& path) {
  auto r = c.Get(path.c_str());
  if (!r || r->status != 200) return {};
  return r->body;
}

// rt-render's output for a scene file and arguments; empty when it failed.
std::string render_cli(const std::string& scene, const std::string& args, const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(RT_TEST_ARTIFACTS) / "progressive";
  std::filesystem::create_directories(dir);
  const std::string in = (dir / (name + ".txt")).string(), out = (dir / (name + ".png")).string();
  {
    std::FILE* f = std::fopen(in.c_str(), "wb");
    std::fwrite(scene.data(), 1, scene.size(), f);
    std::fclose(f);
  }
  const std::string cmd = std::string(RT_RENDER_BIN) + " " + in + " " + out + " " + args + " 2>/dev/null";
  if (std::system(cmd.c_str()) != 0) return {};
  return read_file(out);
}

// Writes actual/expected next to each other when two images differ.
void save_pair(const std::string& name, const std::string& actual, const std::string& expected) {
  const std::filesystem::path dir = std::filesystem::path(RT_TEST_ARTIFACTS) / "progressive";
  std::filesystem::create_directories(dir);
  for (const auto& [suffix, bytes] : {std::pair{".actual.png", &actual}, std::pair{".expected.png", &expected}}) {
    std::FILE* f = std::fopen((dir / (name + suffix)).string().c_str(), "wb");
    std::fwrite(bytes->data(), 1, bytes->size(), f);
    std::fclose(f);
  }
}

struct SseEvent {
  std::string name;
  json data;
  std::chrono::steady_clock::time_point at;
};

// Reads a job's event stream to its end; every event with its arrival time.
// `on_preview` runs for each preview event while the stream is open.
std::vector<SseEvent> read_events(httplib::Client& c, const std::string& id,
                                  const std::function<void(const json&)>& on_preview = {}) {
  std::vector<SseEvent> events;
  std::string buf;
  c.Get(("/v1/jobs/" + id + "/events").c_str(), [&](const char* data, std::size_t len) {
    buf.append(data, len);
    for (std::size_t end; (end = buf.find("\n\n")) != std::string::npos; buf.erase(0, end + 2)) {
      const std::string block = buf.substr(0, end);
      SseEvent e;
      e.at = std::chrono::steady_clock::now();
      std::size_t pos = 0;
      while (pos < block.size()) {
        std::size_t nl = block.find('\n', pos);
        if (nl == std::string::npos) nl = block.size();
        const std::string line = block.substr(pos, nl - pos);
        if (line.rfind("event: ", 0) == 0) e.name = line.substr(7);
        if (line.rfind("data: ", 0) == 0) e.data = json::parse(line.substr(6), nullptr, false);
        pos = nl + 1;
      }
      if (e.name.empty()) continue;
      if (e.name == "preview" && on_preview) on_preview(e.data);
      events.push_back(std::move(e));
    }
    return true;
  });
  return events;
}

// Three glass spheres at RAY_DEPTH 14: about 1.7 s of CPU on one thread for
// 480x360 one sample a pixel, a "long single pass".
std::string glass_scene() {
  return "DIMENSIONS 480 360\nRAY_DEPTH 14\nBG_COLOR 0.5 0.6 0.9\nAMBIENT_LIGHT 0.1 0.1 0.1\n"
         "CAMERA_POSITION 0 1 4\nCAMERA_RIGHT 1 0 0\nCAMERA_UP 0 1 0\nCAMERA_FORWARD 0 0 -1\nCAMERA_FOV_X 1.2\n"
         "NEW_LIGHT\nLIGHT_DIRECTION 0.3 1 0.5\nLIGHT_INTENSITY 1 1 1\n"
         "NEW_PRIMITIVE\nELLIPSOID 1.2 1.2 1.2\nPOSITION -0.8 1 -1\nDIELECTRIC\nIOR 1.5\n"
         "NEW_PRIMITIVE\nELLIPSOID 1.2 1.2 1.2\nPOSITION 0.8 1 -1.5\nDIELECTRIC\nIOR 1.33\n"
         "NEW_PRIMITIVE\nELLIPSOID 0.8 0.8 0.8\nPOSITION 0 0.8 0.5\nDIELECTRIC\nIOR 1.7\n"
         "NEW_PRIMITIVE\nPLANE 0 1 0\nCOLOR 0.3 0.3 0.3\nMETALLIC\n";
}

bool has_trns(const std::string& png) { return png.find("tRNS") != std::string::npos; }

TEST(Progressive, SamplesAndSeedQueryOptionsAreCheckedAndBounded) {
  ServerProcess server({"--max-samples", "64"}, "progressive_options");
  auto c = server.client();
  const std::string scene = small_scene(16, 12, 301);
  expect_problem(c.Post("/v1/jobs?samples=0", scene, "text/plain"), 400);
  expect_problem(c.Post("/v1/jobs?samples=x", scene, "text/plain"), 400);
  expect_problem(c.Post("/v1/jobs?samples=-3", scene, "text/plain"), 400);
  expect_problem(c.Post("/v1/jobs?samples=65", scene, "text/plain"), 413);
  expect_problem(c.Post("/v1/render?samples=65", scene, "text/plain"), 413);
  expect_problem(c.Post("/v1/jobs?seed=-1", scene, "text/plain"), 400);
  expect_problem(c.Post("/v1/jobs?seed=12abc", scene, "text/plain"), 400);
  expect_problem(c.Post("/v1/jobs?seed=18446744073709551616", scene, "text/plain"), 400);

  const json a = submit(c, scene, "?samples=4&seed=7");
  ASSERT_TRUE(a.is_object());
  EXPECT_EQ(a["samples"], 4);
  EXPECT_TRUE(a["samples_done"].is_number_integer());
  EXPECT_TRUE(a["pass"].is_number_integer());
  EXPECT_GE(a["passes"].get<int>(), 1);
  EXPECT_EQ(a["links"]["preview"], "/v1/jobs/" + a["id"].get<std::string>() + "/preview.png");
  // The key (what identical renders share) includes samples and seed.
  const json same = submit(c, scene, "?samples=4&seed=7");
  const json other_seed = submit(c, scene, "?samples=4&seed=8");
  const json other_samples = submit(c, scene, "?samples=2&seed=7");
  const json defaults = submit(c, scene);
  EXPECT_EQ(same["key"], a["key"]);
  EXPECT_TRUE(same["shared"].get<bool>());
  EXPECT_NE(other_seed["key"], a["key"]);
  EXPECT_NE(other_samples["key"], a["key"]);
  EXPECT_NE(defaults["key"], a["key"]);
  EXPECT_EQ(defaults["samples"], 1);
  // ?samples=1&seed=0 is the scene as it is: the same key as no options.
  const json explicit_defaults = submit(c, scene, "?samples=1&seed=0");
  EXPECT_EQ(explicit_defaults["key"], defaults["key"]);

  const json done = wait_terminal(c, a["id"]);
  EXPECT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["samples_done"], 4);
  EXPECT_EQ(done["pass"], done["passes"]);
}

TEST(Progressive, PreviewIs404UnknownAnd409QueuedAndTheFinalImageAfterSuccess) {
  // One render worker on one thread: a held job (RenderHold) occupies it, so the next one stays queued.
  RenderHold hold;
  ServerProcess server(std::vector<std::string>{"--render-threads", "1", "--render-workers", "1"} + hold.args(),
                       "progressive_preview_rules");
  auto c = server.client();
  expect_problem(c.Get("/v1/jobs/nosuchjob/preview.png"), 404);

  const json blocker = submit(c, small_scene(640, 480, 302, 16), "?samples=4");
  ASSERT_TRUE(wait_state(c, blocker["id"], "running"));
  const json queued = submit(c, small_scene(24, 16, 303));
  const std::string qid = queued["id"];
  auto r = c.Get(("/v1/jobs/" + qid + "/preview.png").c_str());
  expect_problem(r, 409);
  const json body = json::parse(r->body, nullptr, false);
  EXPECT_EQ(body["state"], "queued") << r->body;

  c.Delete(("/v1/jobs/" + blocker["id"].get<std::string>()).c_str());
  hold.release();
  const json done = wait_terminal(c, qid);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  auto pv = c.Get(("/v1/jobs/" + qid + "/preview.png").c_str());
  ASSERT_TRUE(pv);
  ASSERT_EQ(pv->status, 200) << pv->body;
  EXPECT_EQ(pv->get_header_value("Content-Type"), "image/png");
  EXPECT_TRUE(pv->body == get_bytes(c, "/v1/jobs/" + qid + "/image.png"));
  EXPECT_EQ(pv->get_header_value("X-Preview-Partial"), "false");
  // The ETag revalidates.
  auto again = c.Get(("/v1/jobs/" + qid + "/preview.png").c_str(), {{"If-None-Match", pv->get_header_value("ETag")}});
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 304);

  // A cancelled job has no preview: 409 with its state (held, so it cannot finish first).
  hold.hold();
  const json cancelled = submit(c, small_scene(640, 480, 304, 16), "?samples=4");
  c.Delete(("/v1/jobs/" + cancelled["id"].get<std::string>()).c_str());
  auto cr = c.Get(("/v1/jobs/" + cancelled["id"].get<std::string>() + "/preview.png").c_str());
  expect_problem(cr, 409);
  EXPECT_EQ(json::parse(cr->body, nullptr, false)["state"], "cancelled");
  // Deleting a finished job's result: preview 410 like its image.
  c.Delete(("/v1/jobs/" + qid).c_str());
  expect_problem(c.Get(("/v1/jobs/" + qid + "/preview.png").c_str()), 410);
}

// GET /v1/jobs/{id}/image.var.pfm (issue 13 item 4): the variance of the
// pixel mean, the same bytes as rt-render --variance (one library call,
// whichever front end); 404 naming the sample count for one sample a pixel.
TEST(Progressive, VarianceOfTheMeanIsThePfmRtRenderWrites) {
  ServerProcess server({}, "progressive_variance");
  auto c = server.client();
  const std::string scene = small_scene(32, 24, 306);
  const json one = submit(c, scene);
  auto r1 = c.Get(("/v1/jobs/" + one["id"].get<std::string>() + "/image.var.pfm").c_str());
  expect_problem(r1, 404);
  EXPECT_EQ(json::parse(r1->body, nullptr, false)["samples"], 1) << r1->body;
  expect_problem(c.Get("/v1/jobs/nosuchjob/image.var.pfm"), 404);

  const json job = submit(c, scene, "?samples=8&seed=3");
  const json done = wait_terminal(c, job["id"]);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  auto r = c.Get(("/v1/jobs/" + job["id"].get<std::string>() + "/image.var.pfm").c_str());
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 200) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "image/x-portable-floatmap");
  EXPECT_EQ(r->get_header_value("X-Image-Channels"), "3");
  EXPECT_EQ(r->body.rfind("PF\n32 24\n", 0), 0u);
  const std::string var_file = (std::filesystem::path(RT_TEST_ARTIFACTS) / "progressive" / "variance.var.pfm").string();
  std::filesystem::remove(var_file);
  ASSERT_FALSE(render_cli(scene, "--samples 8 --seed 3 --variance " + var_file, "variance").empty());
  const std::string cli = read_file(var_file);
  ASSERT_FALSE(cli.empty());
  EXPECT_TRUE(r->body == cli) << "the server's variance differs from rt-render's";
  // Anti-aliased edges vary within a pixel: not all zero.
  bool nonzero = false;
  for (std::size_t i = r->body.size() - 32u * 24u * 12u; i < r->body.size(); ++i) nonzero = nonzero || r->body[i] != 0;
  EXPECT_TRUE(nonzero);
  auto again = c.Get(("/v1/jobs/" + job["id"].get<std::string>() + "/image.var.pfm").c_str(),
                     {{"If-None-Match", r->get_header_value("ETag")}});
  ASSERT_TRUE(again);
  EXPECT_EQ(again->status, 304);
}

TEST(Progressive, CliSamplesAndSeedAreCheckedAndChangeThePixels) {
  const std::string scene = small_scene(48, 32, 305);
  const std::string one = render_cli(scene, "", "cli_one");
  ASSERT_FALSE(one.empty());
  EXPECT_TRUE(render_cli(scene, "--samples 1 --seed 0", "cli_one_explicit") == one);
  EXPECT_TRUE(render_cli(scene, "--samples 0", "cli_zero").empty());
  EXPECT_TRUE(render_cli(scene, "--seed x", "cli_badseed").empty());
  const std::string s4 = render_cli(scene, "--samples 4", "cli_s4");
  ASSERT_FALSE(s4.empty());
  EXPECT_TRUE(s4 != one);  // anti-aliased edges
  EXPECT_TRUE(render_cli(scene, "--samples 4 --seed 0", "cli_s4_again") == s4);
  EXPECT_TRUE(render_cli(scene, "--samples 4 --seed 9", "cli_s4_seed9") != s4);
}

// A progressive job: a preview event per pass (at most every 500 ms), each
// preview decodable, all before `done`; the final image equals rt-render's
// single render of the same scene and samples.
TEST(Progressive, PreviewEventsArriveBeforeDoneAndTheFinalImageEqualsTheCliRender) {
  ServerProcess server({"--render-threads", "1"}, "progressive_events");
  auto c = server.client();
  auto fetch = server.client();
  const std::string scene = small_scene(400, 300, 306, 8);
  const json job = submit(c, scene, "?samples=16");
  const std::string id = job["id"];
  EXPECT_EQ(job["samples"], 16);
  EXPECT_GE(job["passes"].get<int>(), 2);
  int decoded = 0;
  std::set<std::string> distinct;
  const auto events = read_events(c, id, [&](const json& e) {
    auto r = fetch.Get(e["url"].get<std::string>().c_str());
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << e.dump();
    EXPECT_EQ(r->get_header_value("Content-Type"), "image/png");
    const DecodeResult d = decode_image(r->body, 1 << 24);
    ASSERT_TRUE(d.image) << d.error;
    EXPECT_EQ(d.image->width, 400);
    EXPECT_EQ(d.image->height, 300);
    ++decoded;
    distinct.insert(r->body);
  });
  std::vector<const SseEvent*> previews;
  std::size_t done_at = events.size();
  for (std::size_t i = 0; i < events.size(); ++i) {
    if (events[i].name == "preview") previews.push_back(&events[i]);
    if (events[i].name == "done" && done_at == events.size()) done_at = i;
  }
  ASSERT_LT(done_at, events.size());
  ASSERT_GE(previews.size(), 1u);
  EXPECT_EQ(decoded, static_cast<int>(previews.size()));
  int last_pass = 0;
  for (std::size_t k = 0; k < previews.size(); ++k) {
    const json& d = previews[k]->data;
    EXPECT_TRUE(d["pass"].is_number_integer() && d["passes"].is_number_integer() && d["samples"].is_number_integer() &&
                d["url"].is_string()) << d.dump();
    EXPECT_EQ(d["passes"], job["passes"]);
    EXPECT_GE(d["pass"].get<int>(), last_pass);
    last_pass = d["pass"];
    EXPECT_EQ(d["url"].get<std::string>().rfind("/v1/jobs/" + id + "/preview.png?pass=" + std::to_string(last_pass), 0), 0u);
    if (k > 0) {
      // The server sends them >= 500 ms apart; arrival times may shrink the gap a little.
      EXPECT_GE(previews[k]->at - previews[k - 1]->at, std::chrono::milliseconds(400)) << k;
    }
  }
  const json st = json::parse(get_bytes(c, "/v1/jobs/" + id), nullptr, false);
  EXPECT_EQ(st["state"], "succeeded");
  EXPECT_EQ(st["samples_done"], 16);
  EXPECT_EQ(st["pass"], st["passes"]);
  const std::string image = get_bytes(c, "/v1/jobs/" + id + "/image.png");
  const std::string cli = render_cli(scene, "--samples 16", "events_cli16");
  ASSERT_FALSE(cli.empty());
  if (image != cli) save_pair("events_final", image, cli);
  EXPECT_TRUE(image == cli) << "the job's image differs from rt-render --samples 16 (see progressive/events_final.*)";
  EXPECT_TRUE(get_bytes(c, "/v1/jobs/" + id + "/preview.png") == image);
}

// SAMPLES 16: the same bytes on 1 and 2 render threads, and from rt-render.
TEST(Progressive, SixteenSamplesAreByteIdenticalAcrossRenderThreads) {
  const std::string scene = small_scene(96, 64, 307, 6);
  std::vector<std::string> f32, png;
  for (const char* threads : {"1", "2"}) {
    ServerProcess server({"--render-threads", threads}, std::string("progressive_threads_") + threads);
    auto c = server.client();
    const json job = submit(c, scene, "?samples=16&seed=3");
    const json done = wait_terminal(c, job["id"]);
    ASSERT_EQ(done["state"], "succeeded") << done.dump();
    f32.push_back(get_bytes(c, "/v1/jobs/" + job["id"].get<std::string>() + "/image.f32"));
    png.push_back(get_bytes(c, "/v1/jobs/" + job["id"].get<std::string>() + "/image.png"));
  }
  ASSERT_EQ(f32[0].size(), 96u * 64u * 12u);
  EXPECT_TRUE(f32[0] == f32[1]);
  EXPECT_TRUE(png[0] == png[1]);
  EXPECT_TRUE(render_cli(scene, "--samples 16 --seed 3 --threads 2", "threads_cli") == png[0]);
}

// A long single-pass render (samples = 1) shows the tiles done so far, the
// others transparent, before it ends.
TEST(Progressive, LongSinglePassRendersSendPartialPreviews) {
  ServerProcess server({"--render-threads", "1"}, "progressive_partial");
  auto c = server.client();
  auto fetch = server.client();
  const json job = submit(c, glass_scene());
  const std::string id = job["id"];
  int partial = 0;
  const auto events = read_events(c, id, [&](const json& e) {
    if (!e.value("partial", false) || partial >= 2) return;  // two fetches show it; more only slow the render
    auto r = fetch.Get(e["url"].get<std::string>().c_str());
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << e.dump();
    EXPECT_EQ(r->get_header_value("X-Preview-Partial"), "true");
    EXPECT_TRUE(has_trns(r->body)) << "a partial preview has transparent pixels";
    const DecodeResult d = decode_image(r->body, 1 << 24);
    ASSERT_TRUE(d.image) << d.error;
    EXPECT_EQ(d.image->width, 480);
    EXPECT_EQ(e["pass"], 1);
    ++partial;
  });
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.back().name, "done");
  EXPECT_GE(partial, 1) << "no partial preview before done";
  const std::string image = get_bytes(c, "/v1/jobs/" + id + "/image.png");
  EXPECT_FALSE(has_trns(image));
  EXPECT_TRUE(get_bytes(c, "/v1/jobs/" + id + "/preview.png") == image);
}

// The partial previews of a long first pass come from one persistent buffer
// per job (server/jobs/preview_maker.h): each stays decodable, keeps every
// pixel an earlier one showed (a tile of the first pass is final for that
// pass), and shows at least as much of the image as the one before it.
TEST(Progressive, PartialPreviewsStayDecodableAndRefine) {
  ServerProcess server({"--render-threads", "1"}, "progressive_refine");
  auto c = server.client();
  auto fetch = server.client();
  const json job = submit(c, glass_scene());
  const std::string id = job["id"];
  std::vector<Image8> shown;
  const auto events = read_events(c, id, [&](const json& e) {
    if (!e.value("partial", false) || shown.size() >= 3) return;
    auto r = fetch.Get(e["url"].get<std::string>().c_str());
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 200) << e.dump();
    if (r->get_header_value("X-Preview-Partial") != "true") return;  // the render ended meanwhile
    const DecodeResult d = decode_image(r->body, 1 << 24);
    ASSERT_TRUE(d.image) << d.error;
    ASSERT_EQ(d.image->width, 480);
    shown.push_back(*d.image);
  });
  ASSERT_FALSE(events.empty());
  EXPECT_EQ(events.back().name, "done");
  ASSERT_GE(shown.size(), 1u) << "no partial preview before done";
  // The key colour (255, 0, 255) is a pixel not rendered yet.
  auto rendered = [](const Image8& img, std::size_t p) {
    return !(img.rgb[p * 3] == 255 && img.rgb[p * 3 + 1] == 0 && img.rgb[p * 3 + 2] == 255);
  };
  const std::size_t pixels = 480u * 360u;
  std::size_t before = 0;
  for (std::size_t k = 0; k < shown.size(); ++k) {
    std::size_t count = 0;
    for (std::size_t p = 0; p < pixels; ++p) {
      if (!rendered(shown[k], p)) continue;
      ++count;
      if (k > 0 && rendered(shown[k - 1], p)) {
        ASSERT_EQ(std::memcmp(&shown[k].rgb[p * 3], &shown[k - 1].rgb[p * 3], 3), 0) << "pixel " << p << " changed";
      }
    }
    EXPECT_GT(count, 0u) << "preview " << k << " shows nothing";
    EXPECT_LT(count, pixels) << "preview " << k << " is partial but shows every pixel";
    // (Two fetches may both find the newest preview when events come close.)
    EXPECT_GE(count, before) << "preview " << k << " shows less than the one before";
    before = count;
  }
  // Every pixel a partial preview showed is the final image's.
  const DecodeResult fin = decode_image(get_bytes(c, "/v1/jobs/" + id + "/image.png"), 1 << 24);
  ASSERT_TRUE(fin.image);
  const Image8& last = shown.back();
  for (std::size_t p = 0; p < pixels; ++p) {
    if (!rendered(last, p)) continue;
    const bool nudged = fin.image->rgb[p * 3] == 255 && fin.image->rgb[p * 3 + 1] == 0 && fin.image->rgb[p * 3 + 2] == 255;
    if (nudged) continue;  // a rendered key colour is shown one step of blue off
    ASSERT_EQ(std::memcmp(&last.rgb[p * 3], &fin.image->rgb[p * 3], 3), 0) << "pixel " << p;
  }
}

}  // namespace
}  // namespace rt::test
