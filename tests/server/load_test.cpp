// The queue under concurrency, cancellation and a graceful stop, against the
// real rt-server binary.

#include <atomic>
#include <map>
#include <mutex>
#include <set>
#include <thread>

#include "server_process.h"
#include "test_helpers.h"

namespace rt::test {
namespace {

using nlohmann::json;

double metric(httplib::Client& c, const std::string& series) {
  const std::string body = c.Get("/metrics")->body;
  const auto p = body.find("\n" + series + " ");
  return p == std::string::npos ? 0.0 : std::stod(body.substr(p + series.size() + 2));
}

TEST(Load, TwoHundredSubmissionsFromSixteenThreads) {
  ServerProcess server({"--queue-capacity", "24", "--render-workers", "2", "--render-threads", "1",
                        "--retain-results", "1000"},
                       "load_200");
  std::mutex mu;
  std::vector<std::string> accepted;
  int refused = 0, refused_without_retry_after = 0, other = 0;
  std::vector<std::string> others;
  std::atomic<int> next{0};
  std::vector<std::thread> clients;
  for (int t = 0; t < 16; ++t) {
    clients.emplace_back([&] {
      auto c = server.client();
      for (int i = next++; i < 200; i = next++) {
        auto r = c.Post("/v1/jobs", small_scene(48, 32, 1000 + i, 3), "text/plain");
        std::lock_guard lock(mu);
        if (!r) {
          ++other;
          others.push_back("no response: " + httplib::to_string(r.error()));
        } else if (r->status == 202) {
          accepted.push_back(json::parse(r->body)["id"]);
        } else if (r->status == 429) {
          ++refused;
          if (r->get_header_value("Retry-After").empty()) ++refused_without_retry_after;
        } else {
          ++other;
          others.push_back(std::to_string(r->status) + " " + r->body);
        }
      }
    });
  }
  for (auto& t : clients) t.join();
  EXPECT_EQ(other, 0) << (others.empty() ? "" : others.front());
  EXPECT_EQ(refused_without_retry_after, 0);
  EXPECT_EQ(static_cast<int>(accepted.size()) + refused, 200);
  EXPECT_GT(accepted.size(), 0u);
  const std::set<std::string> unique(accepted.begin(), accepted.end());
  EXPECT_EQ(unique.size(), accepted.size()) << "duplicate job ids";

  auto c = server.client();
  for (const auto& id : accepted) {
    const json j = wait_terminal(c, id);
    EXPECT_EQ(j["state"], "succeeded") << id;
  }
  EXPECT_EQ(metric(c, "rt_jobs_accepted_total"), static_cast<double>(accepted.size()));
  EXPECT_EQ(metric(c, "rt_jobs_rejected_total{reason=\"queue_full\"}"), static_cast<double>(refused));
  EXPECT_EQ(metric(c, "rt_jobs{state=\"succeeded\"}"), static_cast<double>(accepted.size()));
  EXPECT_EQ(metric(c, "rt_http_requests_total{route=\"/v1/jobs\",method=\"POST\",code=\"202\"}"),
            static_cast<double>(accepted.size()));
  EXPECT_EQ(metric(c, "rt_http_requests_total{route=\"/v1/jobs\",method=\"POST\",code=\"429\"}"),
            static_cast<double>(refused));
}

TEST(Load, CancelWhileRunningFreesTheWorker) {
  // The job is held running (RenderHold) until it is cancelled: running on any machine.
  RenderHold hold;
  ServerProcess server(std::vector<std::string>{"--render-threads", "1"} + hold.args(), "load_cancel");
  auto c = server.client();
  auto r = c.Post("/v1/jobs", small_scene(300, 200, 1, 10), "text/plain");
  ASSERT_EQ(r->status, 202);
  const std::string id = json::parse(r->body)["id"];
  ASSERT_TRUE(wait_state(c, id, "running"));
  auto d = c.Delete(("/v1/jobs/" + id).c_str());
  ASSERT_EQ(d->status, 200);
  EXPECT_EQ(json::parse(d->body)["state"], "cancelled");
  hold.release();
  // The worker stops and takes the next job.
  auto next = c.Post("/v1/jobs", small_scene(32, 32, 2), "text/plain");
  ASSERT_EQ(next->status, 202);
  const json done = wait_terminal(c, json::parse(next->body)["id"], std::chrono::seconds(20));
  EXPECT_EQ(done["state"], "succeeded");
  const json cancelled = wait_terminal(c, id);
  EXPECT_EQ(cancelled["state"], "cancelled");
  expect_problem(c.Get(("/v1/jobs/" + id + "/image.png").c_str()), 409);
}

TEST(Load, SigtermDrainsWithoutResettingAcceptedRequests) {
  // Requests in flight when the signal arrives: synchronous renders held
  // (RenderHold) until the test has seen the server drain.
  RenderHold hold;
  ServerProcess server(std::vector<std::string>{"--render-threads", "1", "--grace-seconds", "20"} + hold.args(),
                       "load_sigterm");
  std::atomic<int> ok{0}, failed{0};
  std::vector<std::thread> clients;
  for (int i = 0; i < 4; ++i) {
    clients.emplace_back([&, i] {
      auto c = server.client();
      auto r = c.Post("/v1/render", small_scene(400, 300, 300 + i, 5), "text/plain");
      if (r && r->status == 200 && r->body.substr(1, 3) == "PNG") ++ok;
      else ++failed;
    });
  }
  // Wait until every render is accepted (4 jobs exist), then stop the server.
  auto c = server.client();
  for (int i = 0; i < 500; ++i) {
    auto l = c.Get("/v1/jobs");
    if (l && json::parse(l->body)["jobs"].size() == 4) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  const auto t0 = std::chrono::steady_clock::now();
  server.signal(SIGTERM);
  // Draining: readiness off, no new jobs, status still served.
  for (auto until = std::chrono::steady_clock::now() + std::chrono::seconds(20);
       c.Get("/readyz")->status != 503 && std::chrono::steady_clock::now() < until;) {
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  EXPECT_EQ(c.Get("/readyz")->status, 503);
  expect_problem(c.Post("/v1/jobs", small_scene(8, 8, 399), "text/plain"), 503);
  EXPECT_EQ(c.Get("/v1/jobs")->status, 200);
  hold.release();  // the four renders finish within the grace period
  for (auto& t : clients) t.join();
  EXPECT_EQ(ok.load(), 4);
  EXPECT_EQ(failed.load(), 0);
  const auto code = server.wait_exit(std::chrono::seconds(25));
  ASSERT_TRUE(code.has_value()) << "did not exit within the grace period";
  EXPECT_EQ(*code, 0);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, std::chrono::seconds(21));
}

TEST(Load, SigtermCancelsWhatTheGracePeriodCannotFinish) {
  // A render held (RenderHold) past the 1 s grace period: it cannot finish
  // on any machine, so shutdown must cancel it.
  RenderHold hold;
  ServerProcess server(std::vector<std::string>{"--render-threads", "1", "--grace-seconds", "1"} + hold.args(),
                       "load_grace");
  auto c = server.client();
  auto r = c.Post("/v1/jobs", small_scene(64, 48, 1, 10), "text/plain");
  ASSERT_EQ(r->status, 202);
  ASSERT_TRUE(wait_state(c, json::parse(r->body)["id"], "running"));
  server.signal(SIGTERM);
  // A hang guard only: the grace period is 1 s.
  const auto code = server.wait_exit(std::chrono::seconds(30));
  ASSERT_TRUE(code.has_value()) << "shutdown did not cancel the render it could not finish";
  EXPECT_EQ(*code, 0);
  EXPECT_TRUE(read_file(server.log_path()).find("cancelled") != std::string::npos) << read_file(server.log_path());
}

TEST(Load, RenderPastTheTimeLimitFailsAndFreesTheWorker) {
  // The render is held (RenderHold) until the 1 s limit stops it: past the
  // limit on any machine.
  RenderHold hold;
  ServerProcess server(std::vector<std::string>{"--render-threads", "1", "--max-render-seconds", "1"} + hold.args(),
                       "load_time_limit");
  auto c = server.client();
  auto r = c.Post("/v1/jobs", small_scene(64, 48, 1, 12), "text/plain");
  ASSERT_EQ(r->status, 202);
  const json j = wait_terminal(c, json::parse(r->body)["id"], std::chrono::seconds(60));
  EXPECT_EQ(j["state"], "failed");
  ASSERT_TRUE(j["error"].is_object()) << j.dump();
  EXPECT_NE(j["error"]["detail"].get<std::string>().find("limit of 1 s"), std::string::npos) << j.dump();
  hold.release();
  auto next = c.Post("/v1/jobs", small_scene(16, 16, 2), "text/plain");
  EXPECT_EQ(wait_terminal(c, json::parse(next->body)["id"])["state"], "succeeded");
}

}  // namespace
}  // namespace rt::test
