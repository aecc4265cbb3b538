// The shared Redis queue with real processes: two servers and two workers on
// one redis-server per test, and what survives kill -9 of a worker, of the
// accepting server, and a Redis restart.

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <thread>

#include "cluster.h"
#include "core/image/image_io.h"

namespace rt::test {
namespace {

using nlohmann::json;
using Clock = std::chrono::steady_clock;

double seconds_since(Clock::time_point t) { return std::chrono::duration<double>(Clock::now() - t).count(); }

// Polls until the job is terminal, riding out answers other than 200 (a
// server whose Redis is restarting answers 503 for a moment): the last
// status, or {"state": "timeout"}.
json poll_terminal(httplib::Client& c, const std::string& id, std::chrono::seconds timeout) {
  const auto deadline = Clock::now() + timeout;
  json last = {{"state", "timeout"}};
  while (Clock::now() < deadline) {
    auto r = c.Get(("/v1/jobs/" + id).c_str());
    if (r && r->status == 200) {
      json j = json::parse(r->body);
      const std::string s = j["state"];
      if (s == "succeeded" || s == "failed" || s == "cancelled") return j;
      last = j;
      last["state_seen"] = s;
      last["state"] = "timeout";
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(25));
  }
  return last;
}

// Polls until the job's progress reaches `p` (or it is over); the status then.
json poll_progress(httplib::Client& c, const std::string& id, double p, std::chrono::seconds timeout) {
  const auto deadline = Clock::now() + timeout;
  json j;
  while (Clock::now() < deadline) {
    auto r = c.Get(("/v1/jobs/" + id).c_str());
    if (r && r->status == 200) {
      j = json::parse(r->body);
      if (j["progress"].get<double>() >= p || (j["state"] != "queued" && j["state"] != "running")) return j;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return j;
}

std::string submit(httplib::Client& c, const std::string& scene) {
  auto r = c.Post("/v1/jobs", scene, "text/plain");
  if (!r || r->status != 202) {
    ADD_FAILURE() << "submit: " << (r ? std::to_string(r->status) + " " + r->body : "no response");
    return {};
  }
  return json::parse(r->body)["id"];
}

std::string png_of(httplib::Client& c, const std::string& id) {
  auto r = c.Get(("/v1/jobs/" + id + "/image.png").c_str());
  if (!r || r->status != 200) return "status " + (r ? std::to_string(r->status) + " " + r->body : "none");
  return r->body;
}

bool log_has(const std::string& path, const std::string& what) { return file_text(path).find(what) != std::string::npos; }

TEST(RedisCluster, JobAcceptedByOneServerIsServedByAnother) {
  RedisServer redis("two_servers");
  const std::vector<std::string> common = {"--redis", redis.url(), "--tile-workers", "1", "--claim-idle-ms", "500"};
  ServerProcess a(common, "redis_two_a");
  ServerProcess b(common, "redis_two_b");
  auto w1 = start_worker(redis, {"--tile-workers", "1"}, "redis_two_w1");
  auto w2 = start_worker(redis, {"--tile-workers", "1"}, "redis_two_w2");
  auto ca = a.client(), cb = b.client();

  const std::string scene = sphere_field(1, 480, 360, 8);
  const std::string id = submit(ca, scene);
  ASSERT_FALSE(id.empty());
  // B knows the job at once, and follows it on its event stream.
  auto seen = cb.Get(("/v1/jobs/" + id).c_str());
  ASSERT_TRUE(seen);
  ASSERT_EQ(seen->status, 200) << seen->body;
  EXPECT_EQ(json::parse(seen->body)["id"], id);
  std::string events;
  std::thread sse([&] {
    auto c = b.client();
    c.Get(("/v1/jobs/" + id + "/events").c_str(), [&](const char* d, std::size_t n) {
      events.append(d, n);
      return events.find("event: done") == std::string::npos;
    });
  });
  const json done = poll_terminal(cb, id, std::chrono::seconds(60));
  sse.join();
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_EQ(done["progress"], 1.0);
  EXPECT_GT(done["rays"].get<std::uint64_t>(), 0u);
  EXPECT_NE(events.find("event: done"), std::string::npos) << events;
  EXPECT_NE(events.find("\"succeeded\""), std::string::npos) << events;

  const std::string expected = reference_png(scene, "two_servers");
  ASSERT_FALSE(expected.empty());
  const std::string from_b = png_of(cb, id);
  EXPECT_TRUE(from_b == expected) << "the PNG from server B differs from rt-render's (" << from_b.size() << " vs "
                                  << expected.size() << " bytes)";
  EXPECT_TRUE(png_of(ca, id) == expected);
  auto f32 = cb.Get(("/v1/jobs/" + id + "/image.f32").c_str());
  ASSERT_TRUE(f32);
  EXPECT_EQ(f32->body.size(), 480u * 360u * 3u * 4u);

  // Listed by B; an identical scene sent to B shares the render.
  const json list = json::parse(cb.Get("/v1/jobs?limit=10")->body);
  bool listed = false;
  for (const auto& j : list["jobs"]) listed = listed || j["id"] == id;
  EXPECT_TRUE(listed) << list.dump();
  auto again = cb.Post("/v1/jobs", scene, "text/plain");
  ASSERT_TRUE(again);
  ASSERT_EQ(again->status, 202);
  const json shared = json::parse(again->body);
  EXPECT_TRUE(shared["shared"].get<bool>());
  EXPECT_EQ(shared["key"], done["key"]);
  EXPECT_TRUE(png_of(ca, shared["id"]) == expected);

  // A job accepted by A and cancelled through B: cancelled everywhere, its tiles gone from the stream.
  const std::string big = submit(ca, sphere_field(2, 960, 720, 16));
  ASSERT_FALSE(big.empty());
  const json running = poll_progress(cb, big, 0.05, std::chrono::seconds(30));
  EXPECT_EQ(running["state"], "running") << running.dump();
  auto del = cb.Delete(("/v1/jobs/" + big).c_str());
  ASSERT_TRUE(del);
  EXPECT_EQ(del->status, 200) << del->body;
  EXPECT_EQ(json::parse(del->body)["state"], "cancelled");
  EXPECT_EQ(json::parse(ca.Get(("/v1/jobs/" + big).c_str())->body)["state"], "cancelled");
  auto rc = redis.client();
  EXPECT_EQ(rc.command({"XLEN", "rt:tiles"}).integer, 0) << "the cancelled job's tiles are still queued";
  EXPECT_EQ(rc.command({"SCARD", "rt:active"}).integer, 0);
}

// The bug, in the Redis store: a cancelled job that shared a render
// keeps the status it had when it was cancelled while the render goes on and
// succeeds for the other job.
TEST(RedisCluster, ACancelledJobsStatusStaysAsItWasWhenItSharedARender) {
  RedisServer redis("cancel_shared");
  ServerProcess a({"--redis", redis.url(), "--tile-workers", "1"}, "redis_cancel_shared");
  auto c = a.client();
  const std::string scene = sphere_field(3, 640, 480, 12);
  const std::string first = submit(c, scene);
  const std::string second = submit(c, scene);
  ASSERT_FALSE(first.empty());
  ASSERT_FALSE(second.empty());
  ASSERT_TRUE(json::parse(c.Get(("/v1/jobs/" + second).c_str())->body)["shared"].get<bool>());
  poll_progress(c, first, 0.05, std::chrono::seconds(30));
  auto del = c.Delete(("/v1/jobs/" + first).c_str());
  ASSERT_TRUE(del);
  ASSERT_EQ(del->status, 200) << del->body;
  const json at_cancel = json::parse(del->body);
  ASSERT_EQ(at_cancel["state"], "cancelled");
  ASSERT_LT(at_cancel["progress"].get<double>(), 1.0) << "the render finished before the cancel: make it longer";
  const json done = poll_terminal(c, second, std::chrono::seconds(120));
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  const json later = json::parse(c.Get(("/v1/jobs/" + first).c_str())->body);
  for (const char* k : {"state", "progress", "started_at", "finished_at", "render_ms", "rays", "error"}) {
    EXPECT_EQ(later[k], at_cancel[k]) << k << ": at cancel " << at_cancel.dump() << "\nlater " << later.dump();
  }
}

TEST(RedisCluster, WorkerKilledMidJobStillSucceedsWithIdenticalBytes) {
  RedisServer redis("kill_worker");
  const std::vector<std::string> tiles = {"--tile-workers", "1", "--claim-idle-ms", "500"};
  // The servers render nothing: every tile goes through the two workers.
  // Long tiles (the accepting server sizes them) leave short gaps between them.
  ServerProcess a({"--redis", redis.url(), "--tile-workers", "0", "--tile-ms", "150"}, "redis_kw_a");
  ServerProcess b({"--redis", redis.url(), "--tile-workers", "0", "--tile-ms", "150"}, "redis_kw_b");
  auto w1 = start_worker(redis, tiles, "redis_kw_w1");
  auto w2 = start_worker(redis, tiles, "redis_kw_w2");
  auto ca = a.client(), cb = b.client();

  const std::string scene = sphere_field(3, 640, 480, 13);
  const auto t0 = Clock::now();
  const std::string id = submit(ca, scene);
  ASSERT_FALSE(id.empty());
  const json mid = poll_progress(cb, id, 0.25, std::chrono::seconds(60));
  ASSERT_EQ(mid["state"], "running") << mid.dump();
  // Kill it while it holds a tile: the dead consumer stays in the group with it.
  auto rc = redis.client();
  const double p = mid["progress"];
  const double before = seconds_since(t0);
  const long long held = kill9_holding_a_tile(rc, *w1);
  const auto t_kill = Clock::now();
  ASSERT_GT(held, 0) << "the worker was never caught holding a tile";
  const json done = poll_terminal(cb, id, std::chrono::seconds(60));
  const double after = seconds_since(t_kill);
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_TRUE(png_of(cb, id) == reference_png(scene, "kill_worker"));
  // One worker does the rest at half the pace; the killed worker's tile waits out the idle time.
  const double rest_alone = (1.0 - p) * before / p * 2.0;
  EXPECT_LT(after, 2.0 * rest_alone + 0.5 + 3.0) << "progress " << p << " after " << before << " s";
  EXPECT_TRUE(log_has(w2->log_path(), "tile_reclaimed")) << "the surviving worker reclaimed nothing";
}

TEST(RedisCluster, AcceptingServerKilledJobStillFinishesOnTheOther) {
  RedisServer redis("kill_server");
  const std::vector<std::string> server_args = {"--redis", redis.url(), "--tile-workers", "0", "--lease-ms", "1000"};
  auto a = std::make_unique<ServerProcess>(server_args, "redis_ks_a");
  ServerProcess b(server_args, "redis_ks_b");
  auto w1 = start_worker(redis, {"--tile-workers", "1", "--lease-ms", "1000"}, "redis_ks_w1");
  auto w2 = start_worker(redis, {"--tile-workers", "1", "--lease-ms", "1000"}, "redis_ks_w2");
  auto cb = b.client();

  const std::string scene = sphere_field(4, 640, 480, 13);
  std::string id;
  {
    auto ca = a->client();
    id = submit(ca, scene);
  }
  ASSERT_FALSE(id.empty());
  const json mid = poll_progress(cb, id, 0.25, std::chrono::seconds(60));
  ASSERT_EQ(mid["state"], "running") << mid.dump();
  a->signal(SIGKILL);
  const auto t_kill = Clock::now();
  const json done = poll_terminal(cb, id, std::chrono::seconds(30));
  ASSERT_EQ(done["state"], "succeeded") << done.dump();
  EXPECT_LT(seconds_since(t_kill), 20.0);
  EXPECT_TRUE(png_of(cb, id) == reference_png(scene, "kill_server"));
  EXPECT_TRUE(log_has(b.log_path(), "taken_over") || log_has(w1->log_path(), "taken_over") ||
              log_has(w2->log_path(), "taken_over"))
      << "nobody took over the assembly";
}

TEST(RedisCluster, TileDeliveredTooOftenFailsItsJobWithAClearError) {
  RedisServer redis("deliveries");
  ServerProcess a({"--redis", redis.url(), "--tile-workers", "0", "--tile-ms", "150"}, "redis_dl_a");
  // One delivery allowed: a tile whose worker died is not retried.
  const std::vector<std::string> tiles = {"--tile-workers", "1", "--claim-idle-ms", "300", "--max-deliveries", "1"};
  auto w1 = start_worker(redis, tiles, "redis_dl_w1");
  auto w2 = start_worker(redis, tiles, "redis_dl_w2");
  auto ca = a.client();
  const std::string id = submit(ca, sphere_field(5, 640, 480, 13));
  ASSERT_FALSE(id.empty());
  const json mid = poll_progress(ca, id, 0.2, std::chrono::seconds(60));
  ASSERT_EQ(mid["state"], "running") << mid.dump();
  auto rc = redis.client();
  ASSERT_GT(kill9_holding_a_tile(rc, *w1), 0) << "the worker was never caught holding a tile";
  const json done = poll_terminal(ca, id, std::chrono::seconds(30));
  ASSERT_EQ(done["state"], "failed") << done.dump();
  const std::string detail = done["error"]["detail"];
  EXPECT_NE(detail.find("delivered"), std::string::npos) << detail;
  EXPECT_NE(detail.find("no worker finished it"), std::string::npos) << detail;
  EXPECT_EQ(rc.command({"XLEN", "rt:tiles"}).integer, 0) << "the failed job's tiles are still queued";
}

TEST(RedisCluster, RedisRestartedMidJobServersReconnectAndTheJobEnds) {
  RedisServer redis("restart");
  const std::vector<std::string> args = {"--redis", redis.url(), "--tile-workers", "1", "--claim-idle-ms", "500"};
  ServerProcess a(args, "redis_rs_a");
  ServerProcess b(args, "redis_rs_b");
  auto w1 = start_worker(redis, {"--tile-workers", "1", "--claim-idle-ms", "500"}, "redis_rs_w1");
  auto ca = a.client(), cb = b.client();

  const std::string scene = sphere_field(6, 640, 480, 13);
  const std::string id = submit(ca, scene);
  ASSERT_FALSE(id.empty());
  const json mid = poll_progress(cb, id, 0.2, std::chrono::seconds(60));
  ASSERT_EQ(mid["state"], "running") << mid.dump();

  redis.kill9();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  // Meanwhile: alive, and the job routes say why they cannot answer.
  auto health = cb.Get("/healthz");
  ASSERT_TRUE(health);
  EXPECT_EQ(health->status, 200);
  auto down = cb.Get(("/v1/jobs/" + id).c_str());
  ASSERT_TRUE(down);
  EXPECT_EQ(down->status, 503);
  EXPECT_EQ(down->get_header_value("Retry-After"), "1");
  EXPECT_NE(down->body.find("unreachable"), std::string::npos) << down->body;

  redis.start();  // same port, empty: no persistence
  const auto t_back = Clock::now();
  const json done = poll_terminal(cb, id, std::chrono::seconds(30));
  ASSERT_NE(done["state"], "timeout") << "the job hung after the Redis restart: " << done.dump();
  EXPECT_LT(seconds_since(t_back), 25.0);
  if (done["state"] == "succeeded") {
    EXPECT_TRUE(png_of(cb, id) == reference_png(scene, "restart"));
  } else {
    EXPECT_EQ(done["state"], "failed") << done.dump();
    EXPECT_FALSE(done["error"]["detail"].get<std::string>().empty());
  }
  // Both servers work on the new Redis.
  const std::string after = submit(cb, sphere_field(7, 64, 48, 4));
  ASSERT_FALSE(after.empty());
  EXPECT_EQ(poll_terminal(ca, after, std::chrono::seconds(20))["state"], "succeeded");
}

// SAMPLES 16 with --redis (issue 12): a tile carries the linear radiance of all
// its samples, so the bytes equal rt-render's for one worker and for two (whose
// tiles are sized from their own measurements); while the job runs, any server
// assembles preview.png from the tiles done so far (the rest transparent), and
// the event stream sends `preview` events before `done`.
TEST(RedisCluster, SixteenSamplesAreByteIdenticalOnOneAndTwoWorkersWithPreviewsFromTiles) {
  const std::string scene = sphere_field(11, 240, 180, 8);
  const std::string query = "/v1/jobs?samples=16&seed=5";
  std::vector<std::string> pngs, f32s, vars;
  int partial_previews = 0;
  std::string events;
  for (int workers = 1; workers <= 2; ++workers) {
    RedisServer redis("samples16_" + std::to_string(workers));
    ServerProcess a({"--redis", redis.url(), "--tile-workers", "1"}, "redis_samples_a" + std::to_string(workers));
    std::unique_ptr<Child> w;
    if (workers == 2) w = start_worker(redis, {"--tile-workers", "1"}, "redis_samples_w");
    auto c = a.client();
    auto r = c.Post(query.c_str(), scene, "text/plain");
    ASSERT_TRUE(r);
    ASSERT_EQ(r->status, 202) << r->body;
    const json job = json::parse(r->body);
    EXPECT_EQ(job["samples"], 16);
    const std::string id = job["id"];
    std::thread sse;
    if (workers == 2) {
      sse = std::thread([&] {
        auto s = a.client();
        s.Get(("/v1/jobs/" + id + "/events").c_str(), [&](const char* d, std::size_t n) {
          events.append(d, n);
          return events.find("event: done") == std::string::npos;
        });
      });
    }
    // Previews while it runs: 409 before the first tile, then partial PNGs.
    const auto deadline = Clock::now() + std::chrono::seconds(120);
    for (;;) {
      auto st = json::parse(c.Get(("/v1/jobs/" + id).c_str())->body);
      if (st["state"] != "queued" && st["state"] != "running") break;
      if (Clock::now() > deadline) break;
      auto pv = c.Get(("/v1/jobs/" + id + "/preview.png").c_str());
      ASSERT_TRUE(pv);
      if (pv->status == 200 && pv->get_header_value("X-Preview-Partial") == "true") {
        EXPECT_NE(pv->body.find("tRNS"), std::string::npos);
        const DecodeResult d = decode_image(pv->body, 1 << 24);
        EXPECT_TRUE(d.image) << d.error;
        ++partial_previews;
      } else if (pv->status != 200) {
        EXPECT_EQ(pv->status, 409) << pv->body;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(150));
    }
    const json done = poll_terminal(c, id, std::chrono::seconds(120));
    if (sse.joinable()) sse.join();
    ASSERT_EQ(done["state"], "succeeded") << done.dump();
    EXPECT_EQ(done["samples_done"], 16);
    EXPECT_EQ(done["pass"], done["passes"]);
    pngs.push_back(png_of(c, id));
    auto f = c.Get(("/v1/jobs/" + id + "/image.f32").c_str());
    ASSERT_TRUE(f);
    f32s.push_back(f->body);
    auto v = c.Get(("/v1/jobs/" + id + "/image.var.pfm").c_str());
    ASSERT_TRUE(v);
    EXPECT_EQ(v->status, 200) << v->body;
    vars.push_back(v->body);
    auto final_preview = c.Get(("/v1/jobs/" + id + "/preview.png").c_str());
    ASSERT_TRUE(final_preview);
    EXPECT_EQ(final_preview->status, 200);
    EXPECT_TRUE(final_preview->body == pngs.back()) << "after success the preview is the final image";
  }
  EXPECT_TRUE(pngs[0] == pngs[1]) << "PNG bytes differ between 1 and 2 workers";
  EXPECT_TRUE(f32s[0] == f32s[1]) << "float bytes differ between 1 and 2 workers";
  EXPECT_EQ(f32s[0].size(), 240u * 180u * 12u);
  EXPECT_TRUE(vars[0] == vars[1]) << "variance bytes differ between 1 and 2 workers";
  // rt-render, one process, the same samples and seed.
  const std::filesystem::path dir = std::filesystem::path(RT_TEST_ARTIFACTS) / "redis";
  std::filesystem::create_directories(dir);
  const std::string in = (dir / "samples16.txt").string(), out = (dir / "samples16.png").string();
  std::ofstream(in, std::ios::binary) << scene;
  const std::string var = (dir / "samples16.var.pfm").string();
  std::filesystem::remove(var);
  ASSERT_EQ(std::system((std::string(RT_RENDER_BIN) + " " + in + " " + out + " --samples 16 --seed 5 --variance " + var +
                         " 2>/dev/null").c_str()), 0);
  EXPECT_TRUE(read_file(out) == pngs[0]) << "the Redis render differs from rt-render --samples 16 --seed 5";
  // The workers' tiles carry whole sums: the variance is rt-render's too.
  EXPECT_TRUE(read_file(var) == vars[0]) << "the Redis variance differs from rt-render --variance";
  EXPECT_GE(partial_previews, 1) << "no partial preview while the job ran";
  const auto preview_at = events.find("event: preview");
  EXPECT_NE(preview_at, std::string::npos) << events.substr(0, 2000);
  EXPECT_LT(preview_at, events.find("event: done")) << events.substr(0, 2000);
}

// A glTF job goes through the shared queue as the canonical JSON of its
// scene (meshes included): a worker renders it to the bytes rt-render makes
// of the same file.
TEST(RedisCluster, GltfJobRendersOnAWorkerAsTheCliDoes) {
  RedisServer redis("gltf");
  ServerProcess a({"--redis", redis.url(), "--tile-workers", "1"}, "redis_gltf_a");
  auto w = start_worker(redis, {"--tile-workers", "1"}, "redis_gltf_w");
  auto c = a.client();
  const std::string file = std::string(RT_EXAMPLES_DIR) + "/mesh-cube.gltf";
  auto r = c.Post("/v1/jobs?width=96&height=64&samples=2", read_file(file), "model/gltf+json");
  ASSERT_TRUE(r);
  ASSERT_EQ(r->status, 202) << r->body;
  const std::string id = json::parse(r->body)["id"];
  const json done = poll_terminal(c, id, std::chrono::seconds(60));
  ASSERT_EQ(done["state"], "succeeded") << done.dump();

  const std::filesystem::path out = std::filesystem::path(RT_TEST_ARTIFACTS) / "redis" / "gltf.png";
  std::filesystem::create_directories(out.parent_path());
  const std::string cmd = std::string(RT_RENDER_BIN) + " " + file + " " + out.string() + " --size 96x64 --samples 2 2>/dev/null";
  ASSERT_EQ(std::system(cmd.c_str()), 0);
  EXPECT_TRUE(png_of(c, id) == read_file(out.string())) << "the worker's PNG differs from rt-render's";
}

TEST(RedisCluster, WorkerOnlyNeedsRedis) {
  const std::string cmd = std::string(RT_SERVER_BIN) + " --worker-only 2>&1";
  FILE* p = popen(cmd.c_str(), "r");
  ASSERT_NE(p, nullptr);
  std::string out;
  char buf[256];
  while (std::fgets(buf, sizeof buf, p) != nullptr) out += buf;
  const int status = pclose(p);
  EXPECT_NE(status, 0);
  EXPECT_NE(out.find("--worker-only needs --redis"), std::string::npos) << out;
}

}  // namespace
}  // namespace rt::test
