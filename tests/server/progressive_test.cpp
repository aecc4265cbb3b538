// Samples per pixel and progressive jobs over HTTP (issue 12): the `samples`
// and `seed` query options, the status fields of the passes, preview.png and
// the SSE `preview` events, against the real rt-server.

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <functional>
#include <set>
#include <string>
#include <vector>

#include "core/image_io.h"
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
  // One render worker on one thread: a long job holds it, so the next one stays queued.
  ServerProcess server({"--render-threads", "1", "--render-workers", "1"}, "progressive_preview_rules");
  auto c = server.client();
  expect_problem(c.Get("/v1/jobs/nosuchjob/preview.png"), 404);

  const json blocker = submit(c, small_scene(640, 480, 302, 16), "?samples=4");
  const json queued = submit(c, small_scene(24, 16, 303));
  const std::string qid = queued["id"];
  auto r = c.Get(("/v1/jobs/" + qid + "/preview.png").c_str());
  expect_problem(r, 409);
  const json body = json::parse(r->body, nullptr, false);
  EXPECT_EQ(body["state"], "queued") << r->body;

  c.Delete(("/v1/jobs/" + blocker["id"].get<std::string>()).c_str());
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

  // A cancelled job has no preview: 409 with its state.
  const json cancelled = submit(c, small_scene(640, 480, 304, 16), "?samples=4");
  c.Delete(("/v1/jobs/" + cancelled["id"].get<std::string>()).c_str());
  auto cr = c.Get(("/v1/jobs/" + cancelled["id"].get<std::string>() + "/preview.png").c_str());
  expect_problem(cr, 409);
  EXPECT_EQ(json::parse(cr->body, nullptr, false)["state"], "cancelled");
  // Deleting a finished job's result: preview 410 like its image.
  c.Delete(("/v1/jobs/" + qid).c_str());
  expect_problem(c.Get(("/v1/jobs/" + qid + "/preview.png").c_str()), 410);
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

}  // namespace
}  // namespace rt::test
