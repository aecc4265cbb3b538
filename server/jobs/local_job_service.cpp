#include "server/jobs/local_job_service.h"

#include <algorithm>
#include <cstdio>
#include <fstream>
#include <new>
#include <random>
#include <stdexcept>
#include <thread>

#include <unistd.h>

#include "core/image/image_io.h"
#include "core/integrators/integrator_name.h"
#include "core/render/pass_schedule.h"
#include "core/render/renderer.h"
#include "server/jobs/preview_maker.h"

namespace rt::server {

using api::JobState;
using Steady = std::chrono::steady_clock;

namespace {
constexpr std::size_t kMaxGoneIds = 100000;  // remembered ids of dropped jobs (for 410 rather than 404)
// A long first pass shows its finished tiles at most this often.
constexpr std::chrono::milliseconds kPreviewInterval{500};

// The fault a scene asks for under --fault-injection (LocalQueueConfig), 0 = none.
int injected_fault(const Scene& s) {
  if (s.background.x != -911.0f || s.background.z != 0.0f) return 0;
  const float k = s.background.y;
  return k == 1.0f ? 1 : k == 2.0f ? 2 : k == 3.0f ? 3 : k == 4.0f ? 4 : 0;
}

// LocalQueueConfig::hold_renders_while: while the file `path` exists and
// the render has done at least the share of its work the file names (empty
// = 0: before the first pixel), waits, until cancelled. Called before the
// render and after each finished tile; test only, so a file read a tile is
// no cost that matters.
void hold_while_file_exists(const std::string& path, double progress, const std::atomic<bool>& cancel) {
  if (path.empty()) return;
  double from = 0.0;
  bool read = false;
  while (!cancel.load(std::memory_order_relaxed) && ::access(path.c_str(), F_OK) == 0) {
    if (!read) {
      std::ifstream in(path);
      if (!(in >> from)) from = 0.0;
      read = true;
      if (progress < from) return;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
}

[[noreturn]] void throw_injected(int fault) {
  switch (fault) {
    case 2: throw std::bad_alloc();
    case 3: throw 42;  // not a std::exception
    case 4: throw std::runtime_error("injected fault: the image could not be encoded");
    default: throw std::runtime_error("injected fault: the render worker threw");
  }
}
}  // namespace

LocalJobService::LocalJobService(LocalQueueConfig config)
    : config_(std::move(config)),
      seconds_counts_(std::size(api::kRenderSecondsBuckets) + 1, 0),
      id_salt_(std::random_device{}()) {
  const int n = std::max(1, config_.workers);
  workers_.reserve(static_cast<std::size_t>(n));
  for (int i = 0; i < n; ++i) workers_.emplace_back([this] { worker_loop(); });
  if (config_.max_render_time.count() > 0) watchdog_ = std::thread([this] { watchdog_loop(); });
}

// A scene can ask for more rays than any deadline allows (dielectric chains
// double per bounce): renders past max_render_time are stopped and fail.
void LocalJobService::watchdog_loop() {
  std::unique_lock lock(mu_);
  while (!stopping_) {
    watchdog_wake_.wait_for(lock, std::chrono::milliseconds(200));
    const auto now = api::Clock::now();
    for (auto& [key, r] : by_key_) {
      if (r->state == JobState::running && r->started_at && now - *r->started_at > config_.max_render_time) {
        r->timed_out = true;
        r->cancel.store(true, std::memory_order_relaxed);
      }
    }
  }
}

LocalJobService::~LocalJobService() { cancel_all_and_stop(); }

std::string LocalJobService::new_id() {
  // Unpredictable enough that ids are not guessable in sequence, unique by the counter.
  std::mt19937_64 mix(id_salt_ ^ (++id_counter_ * 0x9E3779B97F4A7C15ULL));
  char buf[32];
  std::snprintf(buf, sizeof buf, "j%06llx%010llx", static_cast<unsigned long long>(id_counter_ & 0xffffff),
                static_cast<unsigned long long>(mix() & 0xffffffffffULL));
  return buf;
}

void LocalJobService::log(nlohmann::json record) const {
  if (config_.log) config_.log(record);
}

api::SubmitResult LocalJobService::submit(api::SubmitRequest req) {
  std::unique_lock lock(mu_);
  evict_locked();
  api::SubmitResult out;
  if (draining() || stopping_) {
    out.outcome = api::SubmitOutcome::shutting_down;
    return out;
  }
  std::shared_ptr<Render> render;
  bool shared = false;
  if (auto it = by_key_.find(req.key); it != by_key_.end()) {
    render = it->second;
    shared = true;
  } else {
    if (queue_.size() >= config_.queue_capacity) {
      out.outcome = api::SubmitOutcome::queue_full;
      // A rough wait: the queue drains about one render per worker per second or so.
      out.retry_after_s = static_cast<int>(std::clamp<std::size_t>(queue_.size() / std::max(1, config_.workers), 1, 60));
      return out;
    }
    render = std::make_shared<Render>();
    render->key = req.key;
    render->scene = std::move(req.scene);
    render->options = req.options;
    render->passes = static_cast<int>(pass_schedule(render->scene.samples).size());
    by_key_.emplace(render->key, render);
    queue_.push_back(render);
    work_.notify_one();
  }
  ++render->refs;
  if (shared) ++shared_total_;
  Job job;
  job.id = new_id();
  job.created_at = api::Clock::now();
  job.render = render;
  job.warnings = std::move(req.warnings);
  job.shared = shared;
  const std::string id = job.id;
  auto [it, ok] = jobs_.emplace(id, std::move(job));
  job_order_.push_back(id);
  trim_jobs_locked();
  out.status = status_locked(it->second);
  log({{"event", "job"}, {"job", id}, {"state", api::to_string(out.status->state)}, {"key", render->key.substr(0, 16)},
       {"shared", shared}, {"width", render->scene.width}, {"height", render->scene.height}});
  changed_.notify_all();
  return out;
}

api::JobStatus LocalJobService::status_locked(const Job& j) const {
  if (j.frozen) return *j.frozen;
  const Render& r = *j.render;
  api::JobStatus s;
  s.id = j.id;
  s.state = j.cancelled ? JobState::cancelled : r.state;
  s.progress = r.progress;
  s.width = r.scene.width;
  s.height = r.scene.height;
  s.created_at = j.created_at;
  s.started_at = r.started_at;
  s.finished_at = r.finished_at;
  s.render_ms = r.render_ms;
  s.rays = r.rays;
  s.samples = r.scene.samples;
  s.samples_done = r.samples_done;
  s.pass = r.pass;
  s.passes = r.passes;
  s.preview_seq = r.preview_seq;
  if (r.preview) {
    s.preview_samples = r.preview->info().samples;
    s.preview_partial = r.preview->info().partial;
  }
  s.integrator = std::string(integrator_name(r.scene.integrator));
  s.warnings = j.warnings;
  s.error = r.error;
  if (j.cancelled) {
    s.error = api::JobError{"/problems/cancelled", "Cancelled", "the job was cancelled by a DELETE request"};
    if (!s.finished_at) s.finished_at = api::Clock::now();
  }
  s.key = r.key;
  s.shared = j.shared;
  s.version = r.version + j.version;
  return s;
}

bool LocalJobService::gone_locked(const Job& j) const {
  return j.deleted || (j.render->evicted && !j.cancelled);
}

api::JobLookup LocalJobService::lookup(const std::string& id, api::Want what) {
  std::shared_ptr<PreviewSnapshot> snap;
  api::JobLookup out;
  {
    std::lock_guard lock(mu_);
    evict_locked();
    auto it = jobs_.find(id);
    if (it == jobs_.end()) return {gone_.count(id) ? api::Lookup::gone : api::Lookup::unknown, std::nullopt};
    const Job& j = it->second;
    out.status = status_locked(j);
    const JobState st = out.status->state;
    if (gone_locked(j)) out.lookup = api::Lookup::gone;
    else if (what == api::Want::status) out.lookup = api::Lookup::found;
    else if (what == api::Want::result) {
      if (st != JobState::succeeded || !j.render->result) out.lookup = api::Lookup::not_ready;
      else {
        out.lookup = api::Lookup::found;
        out.result = j.render->result;
      }
    } else if ((st != JobState::running && st != JobState::succeeded) || !j.render->preview) {
      out.lookup = api::Lookup::not_ready;
    } else {
      snap = j.render->preview;
    }
  }
  if (snap) {
    out.lookup = api::Lookup::found;
    out.preview = snap->encoded();  // outside the lock: the first ask encodes
  }
  return out;
}

std::vector<api::JobStatus> LocalJobService::list(std::size_t limit, std::optional<JobState> state) {
  std::lock_guard lock(mu_);
  evict_locked();
  std::vector<api::JobStatus> out;
  for (auto it = job_order_.rbegin(); it != job_order_.rend() && out.size() < limit; ++it) {
    const Job& j = jobs_.at(*it);
    if (gone_locked(j)) continue;
    api::JobStatus s = status_locked(j);
    if (state && s.state != *state) continue;
    out.push_back(std::move(s));
  }
  return out;
}

void LocalJobService::release_locked(Render& r) {
  if (--r.refs > 0) return;
  if (r.state == JobState::queued || r.state == JobState::running) {
    r.cancel.store(true, std::memory_order_relaxed);
    if (r.state == JobState::queued) {
      auto q = std::find_if(queue_.begin(), queue_.end(), [&](const auto& p) { return p.get() == &r; });
      if (q != queue_.end()) queue_.erase(q);
      r.state = JobState::cancelled;
      r.finished_at = api::Clock::now();
      ++r.version;
    }
    if (auto it = by_key_.find(r.key); it != by_key_.end() && it->second.get() == &r) by_key_.erase(it);
  }
}

api::JobLookup LocalJobService::cancel(const std::string& id) {
  std::lock_guard lock(mu_);
  evict_locked();
  auto it = jobs_.find(id);
  if (it == jobs_.end()) return {gone_.count(id) ? api::Lookup::gone : api::Lookup::unknown, std::nullopt};
  Job& j = it->second;
  if (gone_locked(j)) return {api::Lookup::gone, status_locked(j)};
  const JobState before = status_locked(j).state;
  if (j.cancelled || (api::is_terminal(before) && before != JobState::succeeded)) {
    return {api::Lookup::found, status_locked(j)};  // already over: nothing to cancel or free
  }
  if (before == JobState::succeeded) {
    j.deleted = true;
    ++j.version;
    if (--j.render->refs <= 0) evict_render_locked(j.render);
    log({{"event", "job"}, {"job", id}, {"state", "deleted"}});
  } else {
    j.cancelled = true;
    ++j.version;
    release_locked(*j.render);
    j.frozen = status_locked(j);  // from now on this job's status is this one
    log({{"event", "job"}, {"job", id}, {"state", "cancelled"}, {"was", api::to_string(before)}});
  }
  changed_.notify_all();
  return {api::Lookup::found, status_locked(j)};
}

api::JobLookup LocalJobService::wait_for_change(const std::string& id, std::uint64_t seen,
                                                   std::chrono::milliseconds timeout) {
  std::unique_lock lock(mu_);
  const auto deadline = Steady::now() + timeout;
  for (;;) {
    auto it = jobs_.find(id);
    if (it == jobs_.end()) return {gone_.count(id) ? api::Lookup::gone : api::Lookup::unknown, std::nullopt};
    api::JobStatus s = status_locked(it->second);
    if (gone_locked(it->second)) return {api::Lookup::gone, std::move(s)};
    if (s.version > seen || changed_.wait_until(lock, deadline) == std::cv_status::timeout) {
      it = jobs_.find(id);
      if (it == jobs_.end()) return {api::Lookup::gone, std::nullopt};
      return {api::Lookup::found, status_locked(it->second)};
    }
  }
}

void LocalJobService::set_diff(const std::string& id, std::string png) {
  std::lock_guard lock(mu_);
  if (auto it = jobs_.find(id); it != jobs_.end()) it->second.diff_png = std::move(png);
}

std::optional<std::string> LocalJobService::diff(const std::string& id) {
  std::lock_guard lock(mu_);
  auto it = jobs_.find(id);
  if (it == jobs_.end()) return std::nullopt;
  return it->second.diff_png;
}

api::QueueStats LocalJobService::stats() {
  std::lock_guard lock(mu_);
  evict_locked();
  api::QueueStats s;
  for (const auto& [id, j] : jobs_) {
    if (gone_locked(j)) continue;
    switch (status_locked(j).state) {
      case JobState::queued: ++s.queued; break;
      case JobState::running: ++s.running; break;
      case JobState::succeeded: ++s.succeeded; break;
      case JobState::failed: ++s.failed; break;
      case JobState::cancelled: ++s.cancelled; break;
    }
  }
  s.queue_depth = queue_.size();
  s.queue_capacity = config_.queue_capacity;
  s.rays_total = rays_total_;
  s.renders_total = renders_total_;
  s.shared_total = shared_total_;
  s.retained_bytes = retained_bytes_;
  s.render_seconds_counts = seconds_counts_;
  s.render_seconds_sum = seconds_sum_;
  return s;
}

bool LocalJobService::wait_idle(Steady::time_point deadline) {
  std::unique_lock lock(mu_);
  return changed_.wait_until(lock, deadline, [&] { return queue_.empty() && running_ == 0; });
}

void LocalJobService::cancel_all_and_stop() {
  {
    std::lock_guard lock(mu_);
    if (stopping_ && workers_.empty()) return;
    stopping_ = true;
    begin_drain();
    for (auto& r : queue_) {
      r->cancel.store(true);
      r->state = JobState::cancelled;
      r->finished_at = api::Clock::now();
      r->error = api::JobError{"/problems/cancelled", "Cancelled", "the server shut down before the job ran"};
      ++r->version;
      by_key_.erase(r->key);
    }
    queue_.clear();
    for (auto& [key, r] : by_key_) {
      if (r->state == JobState::running) r->cancel.store(true);
    }
    work_.notify_all();
    changed_.notify_all();
    watchdog_wake_.notify_all();
  }
  for (auto& t : workers_) {
    if (t.joinable()) t.join();
  }
  workers_.clear();
  if (watchdog_.joinable()) watchdog_.join();
}

void LocalJobService::worker_loop() {
  for (;;) {
    std::shared_ptr<Render> r;
    {
      std::unique_lock lock(mu_);
      work_.wait(lock, [&] { return stopping_ || !queue_.empty(); });
      if (queue_.empty()) return;  // stopping
      r = queue_.front();
      queue_.pop_front();
      r->state = JobState::running;
      r->started_at = api::Clock::now();
      ++r->version;
      ++running_;
      changed_.notify_all();
    }
    log({{"event", "render"}, {"key", r->key.substr(0, 16)}, {"state", "running"}});
    run_render(r);
  }
}

std::shared_ptr<api::RenderResult> LocalJobService::render_image(Render& r, RenderStats& stats) {
  RenderOptions opt = r.options;
  opt.threads = config_.render_threads;
  auto progress = [this, raw = &r](int done, int total, std::uint64_t rays) {
    hold_while_file_exists(config_.hold_renders_while, static_cast<double>(done) / static_cast<double>(total),
                           raw->cancel);
    std::lock_guard lock(mu_);
    raw->progress = static_cast<double>(done) / static_cast<double>(total);
    raw->rays = std::max(raw->rays, rays);  // tiles finish out of order: keep it monotonic
    ++raw->version;
    changed_.notify_all();
  };
  PreviewMaker previews(r.scene.width, r.scene.height, kPreviewInterval,
                        [this, raw = &r](PreviewPixels pixels, int pass, int samples, bool partial) {
                          api::Preview info;
                          info.pass = pass;
                          info.samples = samples;
                          info.partial = partial;
                          std::lock_guard lock(mu_);
                          info.seq = raw->preview_seq + 1;
                          if (!partial) {
                            raw->pass = pass;
                            raw->samples_done = samples;
                          }
                          publish_preview_locked(*raw, std::make_shared<PreviewSnapshot>(
                                                           std::move(pixels), raw->scene.integrator, std::move(info)));
                        });
  const int fault = config_.fault_injection ? injected_fault(r.scene) : 0;
  if (fault != 0 && fault != 4) throw_injected(fault);
  hold_while_file_exists(config_.hold_renders_while, 0.0, r.cancel);  // a cancel here stops the render at once
  HdrImage variance;
  HdrImage hdr = rt::render(
      r.scene, opt,
      {.progress = progress,
       .cancel = &r.cancel,
       .stats = &stats,
       .on_pass = [&previews](const PassInfo& info, const HdrImage& mean) { previews.on_pass(info, mean); },
       .on_tile = [&previews](const PixelRect& rect, SampleRange range,
                              const HdrImage& sum) { previews.on_tile(rect, range, sum); },
       .variance = &variance});
  if (stats.cancelled) return nullptr;
  if (fault == 4) throw_injected(fault);
  auto result = std::make_shared<api::RenderResult>();
  result->ldr = to_8bit(hdr, r.scene.integrator);
  result->png = encode_png(result->ldr);
  result->hdr = std::move(hdr);
  result->variance = std::move(variance);
  return result;
}

void LocalJobService::succeed_locked(Render& r, const std::shared_ptr<api::RenderResult>& result, double ms) {
  r.state = JobState::succeeded;
  r.progress = 1.0;
  r.result = result;
  r.pass = r.passes;
  r.samples_done = r.scene.samples;
  // From now on the preview is the final image (the PNG the result holds).
  api::Preview fin;
  fin.png = std::shared_ptr<const std::string>(result, &result->png);
  fin.pass = r.passes;
  fin.samples = r.scene.samples;
  fin.seq = ++r.preview_seq;
  r.preview = std::make_shared<PreviewSnapshot>(std::move(fin));
  ++renders_total_;
  const double secs = ms / 1000.0;
  std::size_t b = 0;
  while (b < std::size(api::kRenderSecondsBuckets) && secs > api::kRenderSecondsBuckets[b]) ++b;
  ++seconds_counts_[b];
  seconds_sum_ += secs;
}

void LocalJobService::run_render(const std::shared_ptr<Render>& r) {
  RenderStats stats;
  std::shared_ptr<api::RenderResult> result;
  std::optional<api::JobError> error;
  const auto t0 = Steady::now();
  try {
    result = render_image(*r, stats);
  } catch (const std::exception& e) {
    error = api::JobError{"/problems/internal", "Render failed", e.what()};
  } catch (...) {
    error = api::JobError{"/problems/internal", "Render failed", "unknown error"};
  }
  const double ms = std::chrono::duration<double, std::milli>(Steady::now() - t0).count();

  std::lock_guard lock(mu_);
  --running_;
  r->finished_at = api::Clock::now();
  r->render_ms = ms;
  r->rays = stats.rays;
  rays_total_ += stats.rays;
  ++r->version;
  if (!error && !result && r->timed_out) {
    error = api::JobError{"/problems/render-time-limit", "Render time limit exceeded",
                          "the render ran longer than the limit of " + std::to_string(config_.max_render_time.count()) +
                              " s and was stopped"};
  }
  if (error) {
    r->state = JobState::failed;
    r->error = error;
  } else if (!result) {
    r->state = JobState::cancelled;
    if (!r->error) r->error = api::JobError{"/problems/cancelled", "Cancelled", "the render was cancelled"};
  } else {
    succeed_locked(*r, result, ms);
  }
  if (r->state != JobState::succeeded || r->refs <= 0) {
    if (auto it = by_key_.find(r->key); it != by_key_.end() && it->second == r) by_key_.erase(it);
    r->result.reset();
    r->preview.reset();
  } else {
    retained_.push_back(r);
    retained_bytes_ += result->bytes();
    evict_locked();
  }
  log({{"event", "render"}, {"key", r->key.substr(0, 16)}, {"state", api::to_string(r->state)},
       {"render_ms", ms}, {"rays", stats.rays}, {"error", r->error ? r->error->detail : ""}});
  changed_.notify_all();
}

void LocalJobService::publish_preview_locked(Render& r, std::shared_ptr<PreviewSnapshot> p) {
  r.preview = std::move(p);
  r.preview_seq = r.preview->info().seq;
  ++r.version;
  changed_.notify_all();
}

void LocalJobService::evict_render_locked(const std::shared_ptr<Render>& r) {
  if (r->result) retained_bytes_ -= r->result->bytes();
  r->result.reset();
  r->preview.reset();
  r->evicted = true;
  ++r->version;
  retained_.remove(r);
  if (auto it = by_key_.find(r->key); it != by_key_.end() && it->second == r) by_key_.erase(it);
}

void LocalJobService::evict_locked() {
  const auto now = api::Clock::now();
  while (!retained_.empty()) {
    const auto& oldest = retained_.front();
    const bool too_old = oldest->finished_at && now - *oldest->finished_at > config_.max_result_age;
    if (retained_.size() <= config_.max_results && retained_bytes_ <= config_.max_result_bytes && !too_old) break;
    log({{"event", "evict"}, {"key", oldest->key.substr(0, 16)}});
    evict_render_locked(std::shared_ptr<Render>(oldest));
  }
}

void LocalJobService::trim_jobs_locked() {
  // Drop the oldest finished job records past the cap; their ids answer 410 from then on.
  while (jobs_.size() > config_.max_jobs) {
    auto victim = std::find_if(job_order_.begin(), job_order_.end(), [&](const std::string& id) {
      const Job& j = jobs_.at(id);
      return gone_locked(j) || api::is_terminal(status_locked(j).state);
    });
    if (victim == job_order_.end()) break;  // all live: the queue capacity bounds them
    Job& j = jobs_.at(*victim);
    if (!gone_locked(j) && !j.cancelled && j.render->state == JobState::succeeded && --j.render->refs <= 0) {
      evict_render_locked(j.render);
    }
    gone_.insert(*victim);
    gone_order_.push_back(*victim);
    if (gone_order_.size() > kMaxGoneIds) {
      gone_.erase(gone_order_.front());
      gone_order_.pop_front();
    }
    jobs_.erase(*victim);
    job_order_.erase(victim);
  }
}

}  // namespace rt::server
