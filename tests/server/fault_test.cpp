// Faults against the real rt-server: a render worker that throws fails its
// job alone; clients that vanish mid-download or mid-stream cost nothing;
// SIGTERM drains as API.md says while idle connections and streams are open.

#include <atomic>
#include <thread>
#include <vector>

#include "raw_http.h"
#include "server_process.h"
#include "test_helpers.h"

namespace rt::test {
namespace {

using nlohmann::json;
using namespace std::chrono_literals;
using Steady = std::chrono::steady_clock;

// A scene that --fault-injection makes fail in its render worker (LocalQueueConfig::fault_injection).
std::string fault_scene(int kind) {
  std::string s = small_scene(32, 24, 0, 3);
  const auto b = s.find("BG_COLOR");
  s.replace(b, s.find('\n', b) - b, "BG_COLOR -911 " + std::to_string(kind) + " 0");
  return s;
}

double metric(httplib::Client& c, const std::string& series) {
  auto r = c.Get("/metrics");
  if (!r) return -1.0;
  const auto p = r->body.find("\n" + series + " ");
  return p == std::string::npos ? -1.0 : std::stod(r->body.substr(p + series.size() + 2));
}

// Polls a metric until it equals `want` or the timeout passes; its last value.
double wait_metric(httplib::Client& c, const std::string& series, double want, std::chrono::milliseconds timeout) {
  const auto deadline = Steady::now() + timeout;
  double v = metric(c, series);
  while (v != want && Steady::now() < deadline) {
    std::this_thread::sleep_for(20ms);
    v = metric(c, series);
  }
  return v;
}

TEST(Faults, ThrowingRenderFailsOnlyItsJobAndTheWorkerGoesOn) {
  // One worker: the next job runs on the very worker that just failed.
  ServerProcess server({"--fault-injection", "1", "--render-workers", "1", "--render-threads", "2"}, "fault_throw");
  auto c = server.client();
  struct Case {
    int kind;
    const char* detail;
  };
  int n = 0;
  for (const Case k : {Case{1, "the render worker threw"}, Case{2, "bad_alloc"}, Case{3, "unknown error"},
                       Case{4, "could not be encoded"}}) {
    auto bad = c.Post("/v1/jobs", fault_scene(k.kind), "text/plain");
    ASSERT_EQ(bad->status, 202) << bad->body;
    auto good = c.Post("/v1/jobs", small_scene(32, 24, 400 + ++n, 3), "text/plain");
    ASSERT_EQ(good->status, 202) << good->body;
    const std::string bad_id = json::parse(bad->body)["id"];
    const json failed = wait_terminal(c, bad_id);
    EXPECT_EQ(failed["state"], "failed") << failed.dump();
    EXPECT_EQ(failed["error"]["type"], "/problems/internal");
    EXPECT_NE(failed["error"]["detail"].get<std::string>().find(k.detail), std::string::npos) << failed.dump();
    auto img = c.Get(("/v1/jobs/" + bad_id + "/image.png").c_str());
    expect_problem(img, 409);
    EXPECT_EQ(json::parse(img->body)["state"], "failed");
    EXPECT_EQ(wait_terminal(c, json::parse(good->body)["id"])["state"], "succeeded") << "kind " << k.kind;
  }
  // A synchronous render of a failing scene: 500 with the failed job's status.
  auto sync = c.Post("/v1/render", fault_scene(1), "text/plain");
  expect_problem(sync, 500);
  EXPECT_EQ(json::parse(sync->body)["job"]["state"], "failed");
  EXPECT_EQ(metric(c, "rt_jobs{state=\"failed\"}"), 5.0);
  EXPECT_EQ(metric(c, "rt_jobs{state=\"succeeded\"}"), 4.0);
  EXPECT_EQ(c.Get("/healthz")->status, 200);
}

TEST(Faults, FaultInjectionIsOffByDefault) {
  ServerProcess server({}, "fault_off");
  auto c = server.client();
  auto r = c.Post("/v1/jobs", fault_scene(1), "text/plain");
  ASSERT_EQ(r->status, 202);
  EXPECT_EQ(wait_terminal(c, json::parse(r->body)["id"])["state"], "succeeded");
}

TEST(Faults, ClientsThatDisconnectMidDownloadCostNothing) {
  // Six HTTP threads: forty abandoned downloads would starve them if any stayed stuck.
  ServerProcess server({"--http-threads", "4", "--max-streams", "2", "--render-threads", "2"}, "fault_download");
  auto c = server.client();
  auto r = c.Post("/v1/jobs", small_scene(1024, 768, 1, 2), "text/plain");
  const std::string id = json::parse(r->body)["id"];
  ASSERT_EQ(wait_terminal(c, id)["state"], "succeeded");
  const std::string get = "GET /v1/jobs/" + id + "/image.f32 HTTP/1.1\r\nHost: t\r\n\r\n";  // 9.4 MB
  for (int i = 0; i < 40; ++i) {
    RawConn conn(server.port());
    conn.send(get);
    const std::string got = conn.read_at_least(65536, 10s);
    ASSERT_EQ(status_of(got), 200);
  }  // each closes with most of the image unread
  EXPECT_EQ(wait_metric(c, "rt_http_threads_busy", 1.0, 3s), 1.0);  // only the /metrics request itself
  auto full = c.Get(("/v1/jobs/" + id + "/image.f32").c_str());
  ASSERT_TRUE(full);
  EXPECT_EQ(full->body.size(), 1024u * 768u * 12u);
  EXPECT_EQ(c.Get("/healthz")->status, 200);
}

TEST(Faults, ClientsThatDisconnectMidStreamCostNothing) {
  // One worker held busy (RenderHold: it waits on a file the test removes,
  // however fast the machine), so the second job stays queued: its stream
  // has nothing to say, and with a 60 s heartbeat writes nothing that would
  // fail. Only noticing the closed socket frees the stream.
  RenderHold hold;
  ServerProcess server(std::vector<std::string>{"--max-streams", "4", "--render-workers", "1", "--render-threads", "1",
                                                "--heartbeat-ms", "60000"} + hold.args(),
                       "fault_stream");
  auto c = server.client();
  auto busy = c.Post("/v1/jobs", small_scene(64, 48, 1, 3), "text/plain");
  auto queued = c.Post("/v1/jobs", small_scene(64, 48, 2, 3), "text/plain");
  const std::string busy_id = json::parse(busy->body)["id"];
  const std::string id = json::parse(queued->body)["id"];
  ASSERT_TRUE(wait_state(c, busy_id, "running"));
  for (int round = 0; round < 3; ++round) {
    std::vector<RawConn> streams;
    for (int i = 0; i < 4; ++i) {
      streams.emplace_back(server.port());
      streams.back().send("GET /v1/jobs/" + id + "/events HTTP/1.1\r\nHost: t\r\n\r\n");
      std::string got;
      for (int k = 0; k < 50 && got.find("event: state") == std::string::npos; ++k) got += streams.back().read_for(100ms);
      ASSERT_NE(got.find("200 OK"), std::string::npos) << "round " << round << " stream " << i << ": " << got;
      ASSERT_NE(got.find("event: state"), std::string::npos) << got;
    }
    EXPECT_EQ(metric(c, "rt_event_streams"), 4.0);
    expect_problem(c.Get(("/v1/jobs/" + id + "/events").c_str()), 503);  // at the cap
    streams.clear();  // the clients vanish
    EXPECT_EQ(wait_metric(c, "rt_event_streams", 0.0, 3s), 0.0) << "round " << round;
  }
  EXPECT_EQ(json::parse(c.Get(("/v1/jobs/" + id).c_str())->body)["state"], "queued");
  EXPECT_EQ(json::parse(c.Get(("/v1/jobs/" + busy_id).c_str())->body)["state"], "running");
  hold.release();
  EXPECT_EQ(wait_terminal(c, busy_id)["state"], "succeeded");
  EXPECT_EQ(wait_terminal(c, id)["state"], "succeeded");
}

TEST(Faults, SigtermDrainsWithIdleConnectionsAndAnOpenStream) {
  raise_open_files_limit();
  // The job is held running (RenderHold) until the test has seen the server
  // drain, so "a job runs while the signal arrives" holds on any machine.
  RenderHold hold;
  ServerProcess server(std::vector<std::string>{"--render-threads", "1", "--grace-seconds", "20", "--keep-alive", "60"} +
                           hold.args(),
                       "fault_sigterm");
  std::vector<RawConn> idle;
  for (int i = 0; i < 300; ++i) {
    idle.emplace_back(server.port());
    if (i % 2 == 0) {
      idle.back().send("GET /healthz HTTP/1.1\r\nHost: t\r\n\r\n");
      ASSERT_EQ(status_of(idle.back().read_response(10s)), 200);
    }
  }
  auto c = server.client();
  auto r = c.Post("/v1/jobs", small_scene(400, 300, 3, 6), "text/plain");
  const std::string id = json::parse(r->body)["id"];
  std::string stream;
  std::thread watcher([&] {
    auto s = server.client();
    s.Get(("/v1/jobs/" + id + "/events").c_str(), [&](const char* d, std::size_t n) {
      stream.append(d, n);
      return true;
    });
  });
  ASSERT_TRUE(wait_state(c, id, "running"));
  const auto t0 = Steady::now();
  server.signal(SIGTERM);
  // Draining: readiness turns off, the held job keeps the server up, nothing new starts.
  for (auto until = Steady::now() + 20s; c.Get("/readyz")->status != 503 && Steady::now() < until;) {
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_EQ(c.Get("/readyz")->status, 503);
  expect_problem(c.Post("/v1/jobs", small_scene(8, 8, 4), "text/plain"), 503);
  hold.release();  // the running job finishes within the grace period
  watcher.join();
  const auto done = stream.find("event: done");
  ASSERT_NE(done, std::string::npos) << stream.substr(0, 500);
  EXPECT_NE(stream.find("\"state\":\"succeeded\"", done), std::string::npos);
  const auto code = server.wait_exit(25s);
  ASSERT_TRUE(code.has_value()) << "idle connections held up the exit";
  EXPECT_EQ(*code, 0);
  EXPECT_LT(Steady::now() - t0, 21s);
}

}  // namespace
}  // namespace rt::test
