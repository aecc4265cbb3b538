#pragma once
// The embedded in-process job queue: a bounded FIFO of renders, a fixed set of
// render workers, and retained results under count / bytes / age limits.
//
// Identical submissions (same scene key) share one render: each submission
// gets its own job id, and all of them point at the one render while it is
// queued, running or retained. A render is cancelled only when every job that
// shares it has been cancelled.

#include <chrono>
#include <condition_variable>
#include <deque>
#include <functional>
#include <list>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <unordered_map>
#include <unordered_set>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/http/job_service.h"
#include "core/render/renderer.h"
#include "server/jobs/preview_image.h"

namespace rt::server {

struct LocalQueueConfig {
  int workers = 1;                   // renders in parallel
  int render_threads = 0;            // threads per render; 0 = all hardware threads
  std::size_t queue_capacity = 64;   // renders waiting for a worker before 429
  std::size_t max_results = 64;      // retained results, oldest evicted first
  std::size_t max_result_bytes = std::size_t{1} << 30;  // retained result bytes
  std::chrono::seconds max_result_age{3600};            // retained result age
  std::size_t max_jobs = 10000;      // job records kept (finished ones are dropped oldest first)
  std::chrono::seconds max_render_time{600};  // a render running longer fails (0 = no limit)
  // Test only (--fault-injection): a scene whose background is exactly
  // (-911, K, 0) fails in its render worker, K = 1 std::runtime_error,
  // 2 std::bad_alloc, 3 an exception not derived from std::exception, 4 an
  // error while the finished image is encoded. Proves that a failing render
  // fails its own job and nothing else. Checked once per render, never per ray.
  bool fault_injection = false;
  // Test only (--hold-renders-while PATH): while the file PATH exists, every
  // render waits once it has done the share of its work written in the file
  // (empty: before its first pixel; "0.05": after the tile that reaches 5 %),
  // checking its cancel token every 5 ms: DELETE, the time limit and
  // shutdown still stop it. A test that needs a job to stay running, to
  // outlast a time limit or to be cancelled mid-render gets that from a file
  // it creates and removes, not from a render it hopes is slow. Empty = off.
  std::string hold_renders_while;
  // One structured log record per job transition.
  std::function<void(const nlohmann::json&)> log;
};

class LocalJobService final : public api::JobService {
 public:
  explicit LocalJobService(LocalQueueConfig config);
  ~LocalJobService() override;
  LocalJobService(const LocalJobService&) = delete;
  LocalJobService& operator=(const LocalJobService&) = delete;

  api::SubmitResult submit(api::SubmitRequest request) override;
  api::JobLookup lookup(const std::string& id, api::Want what) override;
  std::vector<api::JobStatus> list(std::size_t limit, std::optional<api::JobState> state) override;
  api::JobLookup cancel(const std::string& id) override;
  api::JobLookup wait_for_change(const std::string& id, std::uint64_t seen, std::chrono::milliseconds timeout) override;
  void set_diff(const std::string& id, std::string png) override;
  std::optional<std::string> diff(const std::string& id) override;
  api::QueueStats stats() override;
  bool wait_idle(std::chrono::steady_clock::time_point deadline) override;
  void cancel_all_and_stop() override;

 private:
  struct Render {
    std::string key;
    Scene scene;
    RenderOptions options;
    api::JobState state = api::JobState::queued;
    double progress = 0.0;
    std::optional<api::Clock::time_point> started_at, finished_at;
    std::optional<double> render_ms;
    std::uint64_t rays = 0;
    std::optional<api::JobError> error;
    std::shared_ptr<const api::RenderResult> result;
    bool evicted = false;
    int refs = 0;                  // jobs still interested (not cancelled / deleted)
    std::uint64_t version = 1;
    std::atomic<bool> cancel{false};
    bool timed_out = false;        // cancelled by the watchdog, not by a client
    // Progressive rendering: passes finished, the per-pixel samples of the
    // last one, and the latest preview (null before the first one).
    int pass = 0, passes = 1, samples_done = 0;
    std::uint64_t preview_seq = 0;
    std::shared_ptr<PreviewSnapshot> preview;
  };
  struct Job {
    std::string id;
    api::Clock::time_point created_at;
    std::shared_ptr<Render> render;
    std::vector<api::SceneIssue> warnings;
    bool shared = false;
    bool cancelled = false;   // by its own DELETE while the render was unfinished
    // Its status when it was cancelled: a shared render goes on for the other
    // jobs, and this one's progress, timings and rays must not follow it.
    std::optional<api::JobStatus> frozen;
    bool deleted = false;     // its finished result was deleted
    std::uint64_t version = 0;
    std::optional<std::string> diff_png;
  };

  void worker_loop();
  void watchdog_loop();
  void run_render(const std::shared_ptr<Render>& r);
  // The render of r: its result, or null when it was cancelled; throws what the render throws.
  std::shared_ptr<api::RenderResult> render_image(Render& r, RenderStats& stats);
  // r succeeded with `result` after `ms` milliseconds: its state, final preview and the render counts.
  void succeed_locked(Render& r, const std::shared_ptr<api::RenderResult>& result, double ms);
  void publish_preview_locked(Render& r, std::shared_ptr<PreviewSnapshot> p);
  api::JobStatus status_locked(const Job& j) const;
  bool gone_locked(const Job& j) const;
  void release_locked(Render& r);
  void evict_locked();
  void evict_render_locked(const std::shared_ptr<Render>& r);
  void trim_jobs_locked();
  void log(nlohmann::json record) const;
  std::string new_id();

  LocalQueueConfig config_;
  mutable std::mutex mu_;
  std::condition_variable work_;     // a render was queued, or stopping
  std::condition_variable changed_;  // any job changed
  std::condition_variable watchdog_wake_;  // stopping
  std::unordered_map<std::string, Job> jobs_;
  std::deque<std::string> job_order_;                  // ids, oldest first
  std::unordered_map<std::string, std::shared_ptr<Render>> by_key_;  // queued, running, retained
  std::deque<std::shared_ptr<Render>> queue_;
  std::list<std::shared_ptr<Render>> retained_;        // succeeded, oldest finished first
  std::size_t retained_bytes_ = 0;
  std::unordered_set<std::string> gone_;               // ids of dropped job records
  std::deque<std::string> gone_order_;
  std::size_t running_ = 0;
  bool stopping_ = false;
  std::uint64_t rays_total_ = 0, renders_total_ = 0, shared_total_ = 0;
  std::vector<std::uint64_t> seconds_counts_;
  double seconds_sum_ = 0.0;
  std::uint64_t id_counter_ = 0;
  std::uint64_t id_salt_;
  std::vector<std::thread> workers_;
  std::thread watchdog_;
};

}  // namespace rt::server
