#pragma once
// The job store and render queue as the HTTP routes see it. The in-process
// implementation lives in server/; a shared one (Redis) can stand behind the
// same interface, so the routes never know which one serves them.

#include <atomic>
#include <chrono>
#include <cstdint>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "api/codecs/scene_decode.h"
#include "core/image/image.h"
#include "core/render/render_options.h"
#include "core/scene/scene.h"

namespace rt::api {

enum class JobState : std::uint8_t { queued, running, succeeded, failed, cancelled };

[[nodiscard]] const char* to_string(JobState s);
[[nodiscard]] std::optional<JobState> job_state_from(std::string_view s);
[[nodiscard]] inline bool is_terminal(JobState s) {
  return s == JobState::succeeded || s == JobState::failed || s == JobState::cancelled;
}

using Clock = std::chrono::system_clock;

struct JobError {
  std::string type;    // problem type URI
  std::string title;
  std::string detail;
};

struct JobStatus {
  std::string id;
  JobState state = JobState::queued;
  double progress = 0.0;  // 0..1, share of tiles done
  int width = 0;
  int height = 0;
  Clock::time_point created_at{};
  std::optional<Clock::time_point> started_at;
  std::optional<Clock::time_point> finished_at;
  std::optional<double> render_ms;
  std::uint64_t rays = 0;             // rays traced so far (updated per tile)
  std::string integrator = "whitted"; // integrator_name(): "whitted", "flat" or "path"
  std::vector<SceneIssue> warnings;   // what lenient reading skipped
  std::optional<JobError> error;
  // Progressive rendering (issue 12): the render runs in passes of growing
  // sample counts; samples_done is the per-pixel count of the last finished
  // pass, pass the number of finished passes (0 before the first).
  int samples = 1;                    // samples per pixel asked for
  int samples_done = 0;
  int pass = 0;
  int passes = 1;
  // Grows with every new preview (a finished pass, or the tiles done so far
  // of a long single pass); 0 = no preview yet. Not in the JSON: the SSE
  // stream sends a `preview` event when it grows.
  std::uint64_t preview_seq = 0;
  int preview_samples = 0;            // samples per pixel in the latest preview
  bool preview_partial = false;       // it holds only the tiles done so far of pass `pass` + 1
  std::string key;                    // hash of scene + options + renderer version
  bool shared = false;                // joined a render another job had started
  std::uint64_t version = 0;          // grows on every change; SSE event ids
};

// The finished images of one render; immutable once published.
struct RenderResult {
  HdrImage hdr;       // linear radiance
  Image8 ldr;         // tone-mapped 8-bit
  std::string png;    // encoded once, the format most asked for
  // Per-pixel variance of hdr's mean, linear radiance squared
  // (core/render/pixel_variance.h); empty (0 x 0) for one sample a pixel.
  HdrImage variance;
  [[nodiscard]] std::size_t bytes() const {
    return (hdr.rgb.size() + variance.rgb.size()) * sizeof(float) + ldr.rgb.size() + png.size();
  }
};

struct SubmitRequest {
  Scene scene;
  RenderOptions options;
  std::vector<SceneIssue> warnings;
  std::string key;  // see scene_key()
};

enum class SubmitOutcome : std::uint8_t { accepted, queue_full, shutting_down };

struct SubmitResult {
  SubmitOutcome outcome = SubmitOutcome::accepted;
  std::optional<JobStatus> status;  // when accepted
  int retry_after_s = 1;            // when refused
};

// The latest preview of a job (GET /v1/jobs/{id}/preview.png).
struct Preview {
  std::shared_ptr<const std::string> png;  // pixels not rendered yet are transparent
  int pass = 0;          // the pass it shows (1-based); a partial one while it runs
  int samples = 0;       // samples per pixel in it
  bool partial = false;  // only the tiles done so far of pass `pass`
  std::uint64_t seq = 0; // JobStatus::preview_seq it was made at
};

// Where a job stands when a client asks for it.
enum class Lookup : std::uint8_t { found, unknown, gone, not_ready };

// What a lookup of one job asks for: its status alone, or with its result
// or its latest preview.
enum class Want : std::uint8_t { status, result, preview };

// The answer to a lookup (and to cancel() and wait_for_change(), which
// answer with the status).
struct JobLookup {
  // found, unknown or gone; with Want::result also not_ready (not succeeded),
  // with Want::preview also not_ready (no pass done yet, or failed or cancelled).
  Lookup lookup = Lookup::unknown;
  std::optional<JobStatus> status{};             // found, not_ready, and gone while the record is kept
  std::shared_ptr<const RenderResult> result{};  // found, with Want::result
  std::shared_ptr<const Preview> preview{};      // found, with Want::preview
};

struct QueueStats {
  std::uint64_t queued = 0, running = 0, succeeded = 0, failed = 0, cancelled = 0;  // jobs now
  std::uint64_t queue_depth = 0;     // renders waiting for a worker
  std::uint64_t queue_capacity = 0;
  std::uint64_t rays_total = 0;      // rays traced since start
  std::uint64_t renders_total = 0;   // renders finished since start
  std::uint64_t shared_total = 0;    // submissions that joined an existing render
  std::uint64_t retained_bytes = 0;
  // Histogram of render wall time: counts per bucket of kRenderSecondsBuckets
  // (not cumulative; one more for +Inf), their sum and count.
  std::vector<std::uint64_t> render_seconds_counts;
  double render_seconds_sum = 0.0;
};

inline constexpr double kRenderSecondsBuckets[] = {0.01, 0.05, 0.1, 0.25, 0.5, 1, 2.5, 5, 10, 30, 60, 300};

// Thrown by a JobService whose shared store cannot be reached right now
// (e.g. Redis down or restarting): the routes answer 503 with Retry-After,
// since the same request may well succeed in a moment.
class ServiceUnavailable : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The interface both job services implement: the in-process queue
// (server/jobs/local_job_service.h) and the shared one on Redis
// (server/jobs/redis_job_service.h). The virtual members are what differs
// between them; the rest is written once here, on top of them.
class JobService {
 public:
  virtual ~JobService() = default;

  virtual SubmitResult submit(SubmitRequest request) = 0;
  // The status of a job, with its result or its latest preview when `what`
  // asks for one (see status(), result() and preview()).
  [[nodiscard]] virtual JobLookup lookup(const std::string& id, Want what) = 0;
  // Newest first.
  [[nodiscard]] virtual std::vector<JobStatus> list(std::size_t limit, std::optional<JobState> state) = 0;
  // Cancels a queued or running job, or deletes a finished job's result.
  virtual JobLookup cancel(const std::string& id) = 0;
  // Blocks until the job's version exceeds `seen` or the timeout passes; the
  // status then (nullopt when the job is unknown or gone).
  virtual JobLookup wait_for_change(const std::string& id, std::uint64_t seen, std::chrono::milliseconds timeout) = 0;
  // The diff image of the job's last comparison.
  virtual void set_diff(const std::string& id, std::string png) = 0;
  [[nodiscard]] virtual std::optional<std::string> diff(const std::string& id) = 0;

  [[nodiscard]] virtual QueueStats stats() = 0;
  // Waits until nothing is queued or running, up to the deadline; true if idle.
  virtual bool wait_idle(std::chrono::steady_clock::time_point deadline) = 0;
  // Cancels every queued and running render and waits for the workers to
  // stop; drains first (begin_drain()).
  virtual void cancel_all_and_stop() = 0;

  [[nodiscard]] JobLookup status(const std::string& id) { return lookup(id, Want::status); }
  // The finished images once the job succeeded (not_ready before).
  [[nodiscard]] JobLookup result(const std::string& id) { return lookup(id, Want::result); }
  // The latest preview while the job runs (not_ready before its first one),
  // the final image once it succeeded; not_ready when it failed or was
  // cancelled.
  [[nodiscard]] JobLookup preview(const std::string& id) { return lookup(id, Want::preview); }

  // Stops taking jobs: submit() answers shutting_down from now on. Thread-safe.
  void begin_drain() { draining_.store(true); }
  [[nodiscard]] bool draining() const { return draining_.load(); }

 private:
  std::atomic<bool> draining_{false};
};

// The key identical submissions share: SHA-256 of the canonical JSON scene,
// the render options that change pixels, and the renderer version.
[[nodiscard]] std::string scene_key(const Scene& scene, const RenderOptions& options);

}  // namespace rt::api
