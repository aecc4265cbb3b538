#include "server/jobs/redis_job_service.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <random>

#include "api/codecs/scene_json.h"
#include "core/image/image_io.h"
#include "core/integrators/integrator_name.h"
#include "core/render/renderer.h"
#include "core/accel/world.h"
#include "server/jobs/redis_job_internal.h"
#include "server/jobs/redis_lua.h"

namespace rt::server {

using namespace redis_internal;

namespace {

// A script with its SHA once loaded: EVALSHA sends 40 bytes instead of the body.
struct Script {
  std::string body;
  std::mutex mu;
  std::string sha;
  explicit Script(const char* text) : body(std::string(lua::kPrelude) + text) {}
  std::string get_sha() {
    std::lock_guard lock(mu);
    return sha;
  }
  void set_sha(std::string s) {
    std::lock_guard lock(mu);
    sha = std::move(s);
  }
};

Script& script(const char* text) {
  // One Script per distinct text, made on first use; never freed.
  static std::mutex mu;
  static std::vector<std::pair<const char*, std::unique_ptr<Script>>> all;
  std::lock_guard lock(mu);
  for (auto& [t, s] : all) {
    if (t == text) return *s;
  }
  all.emplace_back(text, std::make_unique<Script>(text));
  return *all.back().second;
}

}  // namespace

RedisJobService::RedisJobService(RedisEndpoint endpoint, RedisQueueConfig config, LocalQueueConfig queue)
    : config_(std::move(config)),
      queue_(std::move(queue)),
      pool_(endpoint, config_.io_timeout),
      seconds_counts_(std::size(api::kRenderSecondsBuckets) + 1, 0) {
  std::random_device rd;
  id_salt_ = (static_cast<std::uint64_t>(rd()) << 32) ^ rd();
  char buf[32];
  std::snprintf(buf, sizeof buf, "%04llx", static_cast<unsigned long long>(id_salt_ & 0xffff));
  process_id_ = hostname() + ":" + std::to_string(getpid()) + ":" + buf;
}

std::unique_ptr<RedisJobService> RedisJobService::create(const std::string& url, RedisQueueConfig config,
                                                         LocalQueueConfig queue, std::string& error) {
  auto ep = parse_redis_url(url, error);
  if (!ep) return nullptr;
  if (config.prefix.empty()) config.prefix = "rt:";
  std::unique_ptr<RedisJobService> svc(new RedisJobService(*ep, std::move(config), std::move(queue)));
  RedisClient c(*ep, svc->config_.io_timeout);
  // Redis may still be starting (compose brings both up together): try for a while.
  const auto deadline = Steady::now() + std::chrono::seconds(15);
  RedisReply info;
  for (;;) {
    info = c.command({"INFO", "server"});
    if (!info.is_error() || Steady::now() >= deadline) break;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  if (info.is_error()) {
    error = "cannot reach Redis at " + ep->url() + ": " + info.str;
    return nullptr;
  }
  const auto pos = info.str.find("redis_version:");
  int major = 0, minor = 0;
  if (pos != std::string::npos) std::sscanf(info.str.c_str() + pos, "redis_version:%d.%d", &major, &minor);
  if (major < 6 || (major == 6 && minor < 2)) {
    error = "Redis at " + ep->url() + " is version " + std::to_string(major) + "." + std::to_string(minor) +
            "; the shared queue needs 6.2 or newer (XAUTOCLAIM)";
    return nullptr;
  }
  const RedisReply g = c.command({"XGROUP", "CREATE", svc->k("tiles"), kGroup, "0", "MKSTREAM"});
  if (g.is_error() && g.str.rfind("BUSYGROUP", 0) != 0) {
    error = "cannot create the tile consumer group: " + g.str;
    return nullptr;
  }
  svc->check_epoch(c);

  int threads = svc->config_.tile_workers;
  if (threads < 0) {
    threads = svc->queue_.render_threads > 0 ? svc->queue_.render_threads
                                             : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  }
  for (int i = 0; i < threads; ++i) svc->tile_threads_.emplace_back([s = svc.get(), i] { s->tile_loop(i); });
  if (threads > 0) svc->heartbeat_thread_ = std::thread([s = svc.get()] { s->heartbeat_loop(); });
  svc->owner_thread_ = std::thread([s = svc.get()] { s->owner_loop(); });
  svc->log({{"event", "redis"}, {"url", ep->url()}, {"prefix", svc->config_.prefix}, {"process", svc->process_id_},
            {"tile_threads", threads}, {"worker_only", svc->config_.worker_only},
            {"claim_idle_ms", svc->config_.claim_idle.count()}, {"lease_ms", svc->config_.lease.count()}});
  return svc;
}

RedisJobService::~RedisJobService() { cancel_all_and_stop(); }

void RedisJobService::log(nlohmann::json record) const {
  if (queue_.log) queue_.log(record);
}

std::string RedisJobService::new_id() {
  std::lock_guard lock(mu_);
  std::mt19937_64 mix(id_salt_ ^ (++id_counter_ * 0x9E3779B97F4A7C15ULL));
  char buf[32];
  std::snprintf(buf, sizeof buf, "%016llx", static_cast<unsigned long long>(mix()));
  return buf;
}

void RedisJobService::unavailable(const RedisReply& r) const {
  if (r.io_failed()) {
    throw RedisUnavailable("the shared job store (Redis at " + pool_.endpoint().url() + ") is unreachable: " + r.str);
  }
  throw std::runtime_error("Redis answered an error: " + r.str);
}

RedisReply RedisJobService::eval(RedisClient& c, const char* text, std::vector<std::string> args) {
  Script& s = script(text);
  Args cmd;
  cmd.reserve(args.size() + 4);
  cmd.emplace_back("EVALSHA");
  cmd.emplace_back(s.get_sha());
  cmd.emplace_back("0");
  cmd.push_back(config_.prefix);
  for (auto& a : args) cmd.push_back(std::move(a));
  if (!cmd[1].empty()) {
    RedisReply r = c.command(cmd);
    if (!is_noscript(r)) return r;
  }
  // Not loaded yet, or Redis restarted and forgot it.
  RedisReply load = c.command({"SCRIPT", "LOAD", s.body});
  if (load.is_error()) return load;
  s.set_sha(load.str);
  cmd[1] = load.str;
  return c.command(cmd);
}

// ---- reading ----------------------------------------------------------------

std::optional<api::JobStatus> RedisJobService::parse_status(const RedisReply& r, api::Lookup& lookup) const {
  const auto code = to_int(r.at(0)).value_or(0);
  if (code == 0) {
    lookup = api::Lookup::unknown;
    return std::nullopt;
  }
  if (code == 1) {
    lookup = api::Lookup::gone;
    return std::nullopt;
  }
  const RedisReply& j = r.at(1);
  const RedisReply& rd = r.at(2);
  api::JobStatus s;
  const bool cancelled = j.at(4).text() == "1";
  const bool deleted = j.at(5).text() == "1";
  const bool render_missing = rd.at(0).is_nil();
  const bool evicted = rd.at(14).text() == "1";
  const auto state = api::job_state_from(rd.at(0).text()).value_or(JobState::failed);
  s.state = cancelled ? JobState::cancelled : state;
  const auto done = to_int(rd.at(1)).value_or(0);
  const auto total = std::max<long long>(1, to_int(rd.at(2)).value_or(1));
  s.progress = state == JobState::succeeded ? 1.0 : static_cast<double>(done) / static_cast<double>(total);
  s.width = static_cast<int>(to_int(rd.at(3)).value_or(0));
  s.height = static_cast<int>(to_int(rd.at(4)).value_or(0));
  s.created_at = from_ms(to_int(j.at(1)).value_or(0));
  if (auto v = to_int(rd.at(5))) s.started_at = from_ms(*v);
  if (auto v = to_int(rd.at(6))) s.finished_at = from_ms(*v);
  if (auto v = to_int(rd.at(7))) s.render_ms = static_cast<double>(*v);
  if (api::is_terminal(state)) s.rays = static_cast<std::uint64_t>(to_int(rd.at(8)).value_or(0));
  s.warnings = warnings_from(j.at(2).text());
  if (!rd.at(9).is_nil()) s.error = api::JobError{rd.at(9).text(), rd.at(10).text(), rd.at(11).text()};
  if (cancelled) {
    s.error = api::JobError{"/problems/cancelled", "Cancelled", "the job was cancelled by a DELETE request"};
    if (!s.finished_at) s.finished_at = from_ms(to_int(j.at(7)).value_or(now_ms()));
  }
  s.key = rd.at(12).text();
  s.shared = j.at(3).text() == "1";
  s.version = static_cast<std::uint64_t>(to_int(rd.at(13)).value_or(0) + to_int(j.at(6)).value_or(0));
  // One pass (a tile renders all its samples); the preview is the tiles
  // done so far, a new one with every tile, then the final image.
  s.samples = parse_options_field(rd.at(20).text()).samples.value_or(1);
  s.passes = 1;
  s.preview_samples = s.samples;
  if (state == JobState::succeeded) {
    s.pass = 1;
    s.samples_done = s.samples;
    s.preview_seq = static_cast<std::uint64_t>(total) + 1;
  } else if (state == JobState::running && done > 0) {
    s.preview_seq = static_cast<std::uint64_t>(done);
    s.preview_partial = true;
  }
  if (cancelled && !j.at(10).is_nil()) {
    // Frozen at cancel time (cancel.lua): a render shared with other jobs goes
    // on, and this job's progress, timings and version must not follow it.
    s.progress = static_cast<double>(to_int(j.at(8)).value_or(0)) / static_cast<double>(total);
    s.started_at.reset();
    if (auto v = to_int(j.at(9))) s.started_at = from_ms(*v);
    s.finished_at = from_ms(to_int(j.at(7)).value_or(now_ms()));
    s.render_ms.reset();
    s.rays = 0;
    s.version = static_cast<std::uint64_t>(to_int(j.at(10)).value_or(0) + to_int(j.at(6)).value_or(0));
  }
  if (render_missing && !cancelled) {
    // A record whose render is gone (trimmed, or lost with Redis's data): nothing to serve.
    s.state = JobState::failed;
    s.error = api::JobError{"/problems/internal", "Render lost", "the shared job store no longer holds this job's render"};
  }
  lookup = (deleted || render_missing || (evicted && !cancelled)) ? api::Lookup::gone : api::Lookup::found;
  return s;
}

api::JobLookup RedisJobService::fetch_status(RedisClient& c, const std::string& id) {
  const RedisReply r = eval(c, lua::kStatus, {id});
  if (r.is_error()) unavailable(r);
  api::JobLookup out;
  out.status = parse_status(r, out.lookup);
  if (out.status) {
    out.status->id = id;
    std::lock_guard lock(mu_);
    if (last_status_.size() > 10000) last_status_.clear();
    last_status_[id] = *out.status;
  }
  return out;
}

api::JobLookup RedisJobService::lookup(const std::string& id, api::Want what) {
  auto c = pool_.acquire();
  switch (what) {
    case api::Want::status: return fetch_status(*c, id);
    case api::Want::result: return fetch_result(*c, id);
    case api::Want::preview: return fetch_preview(*c, id);
  }
  return {};
}

std::vector<api::JobStatus> RedisJobService::list(std::size_t limit, std::optional<JobState> state) {
  auto c = pool_.acquire();
  std::vector<api::JobStatus> out;
  const std::size_t batch = std::max<std::size_t>(limit, 100);
  for (std::size_t start = 0; out.size() < limit; start += batch) {
    const RedisReply ids = c->command({"ZREVRANGE", k("jobs"), std::to_string(start), std::to_string(start + batch - 1)});
    if (ids.is_error()) unavailable(ids);
    if (ids.size() == 0) break;
    Script& s = script(lua::kStatus);
    if (s.get_sha().empty()) eval(*c, lua::kStatus, {"-"});
    std::vector<Args> cmds;
    for (const auto& id : ids.elements) cmds.push_back({"EVALSHA", s.get_sha(), "0", config_.prefix, id.str});
    auto replies = c->pipeline(cmds);
    for (std::size_t i = 0; i < replies.size() && out.size() < limit; ++i) {
      RedisReply r = std::move(replies[i]);
      if (is_noscript(r)) r = eval(*c, lua::kStatus, {ids.elements[i].str});
      if (r.is_error()) unavailable(r);
      api::Lookup l{};
      auto st = parse_status(r, l);
      if (!st || l != api::Lookup::found) continue;
      st->id = ids.elements[i].str;
      if (state && st->state != *state) continue;
      out.push_back(std::move(*st));
    }
    if (ids.size() < batch) break;
  }
  return out;
}

api::JobLookup RedisJobService::cancel(const std::string& id) {
  auto c = pool_.acquire();
  const RedisReply r = eval(*c, lua::kCancel, {id, std::to_string(now_ms())});
  if (r.is_error()) unavailable(r);
  api::JobLookup out = fetch_status(*c, id);
  if (out.status) out.status->id = id;
  const std::string what = r.text();
  if (what == "deleted" || what == "cancelled" || what == "over") {
    if (out.status) out.lookup = api::Lookup::found;
    if (what != "over") log({{"event", "job"}, {"job", id}, {"state", what}});
  }
  return out;
}

std::shared_ptr<const api::RenderResult> RedisJobService::fetch_render_result(RedisClient& c, const std::string& rid,
                                                                               Integrator integrator,
                                                                               const TileGeometry& g, int samples) {
  {
    std::lock_guard lock(results_mu_);
    for (auto it = results_.begin(); it != results_.end(); ++it) {
      if (it->first == rid) {
        auto r = it->second;
        std::rotate(it, it + 1, results_.end());  // most recently used last
        return r;
      }
    }
  }
  RedisReply png = c.command({"GET", k("result:" + rid + ":png")});
  if (png.is_error()) unavailable(png);
  if (png.is_nil()) return nullptr;  // expired with the retention age
  auto res = std::make_shared<api::RenderResult>();
  res->hdr.width = g.width;
  res->hdr.height = g.height;
  const std::size_t n = static_cast<std::size_t>(g.width) * g.height * 3;
  std::string error;
  TileRead read = TileRead::ok;
  if (samples > 1) {
    // The workers' tiles interleave the mean and the variance of the mean,
    // 6 floats a pixel (redis_tile_worker.cpp).
    FloatBuffer both(2 * n);
    read = read_tiles(c, k("result:" + rid + ":hdr"), g, 6 * sizeof(float), reinterpret_cast<char*>(both.data()), error);
    res->hdr.rgb.resize(n);
    res->variance.width = g.width;
    res->variance.height = g.height;
    res->variance.rgb.resize(n);
    for (std::size_t p = 0; p < n / 3; ++p) {
      for (std::size_t ch = 0; ch < 3; ++ch) {
        res->hdr.rgb[p * 3 + ch] = both[p * 6 + ch];
        res->variance.rgb[p * 3 + ch] = both[p * 6 + 3 + ch];
      }
    }
  } else {
    res->hdr.rgb.resize(n, 0.0f);
    read = read_tiles(c, k("result:" + rid + ":hdr"), g, 3 * sizeof(float), reinterpret_cast<char*>(res->hdr.rgb.data()), error);
  }
  if (read == TileRead::io_error) unavailable(RedisReply{RedisReply::Type::io_error, error, 0, {}});
  if (read == TileRead::bad) return nullptr;  // evicted between the two reads
  res->ldr = to_8bit(res->hdr, integrator);
  res->png = std::move(png.str);
  std::lock_guard lock(results_mu_);
  results_.emplace_back(rid, res);
  results_bytes_ += res->bytes();
  while (results_bytes_ > kResultCacheBytes && results_.size() > 1) {
    results_bytes_ -= results_.front().second->bytes();
    results_.erase(results_.begin());
  }
  return res;
}

api::JobLookup RedisJobService::fetch_result(RedisClient& c, const std::string& id) {
  const RedisReply r = eval(c, lua::kStatus, {id});
  if (r.is_error()) unavailable(r);
  api::JobLookup out;
  out.status = parse_status(r, out.lookup);
  if (!out.status) return out;
  out.status->id = id;
  if (out.lookup != api::Lookup::found) return out;
  if (out.status->state != JobState::succeeded) {
    out.lookup = api::Lookup::not_ready;
    return out;
  }
  const std::string rid = r.at(1).at(0).text();
  const RedisReply& rd = r.at(2);
  const Integrator integrator = integrator_from_name(rd.at(15).text()).value_or(Integrator::whitted);
  TileGeometry g;
  g.width = out.status->width;
  g.height = out.status->height;
  g.tile_w = static_cast<int>(to_int(rd.at(16)).value_or(1));
  g.tile_h = static_cast<int>(to_int(rd.at(17)).value_or(1));
  g.cols = static_cast<int>(to_int(rd.at(18)).value_or(0));
  g.rows = static_cast<int>(to_int(rd.at(19)).value_or(0));
  out.result = fetch_render_result(c, rid, integrator, g, out.status->samples);
  out.lookup = out.result ? api::Lookup::found : api::Lookup::gone;
  return out;
}

api::JobLookup RedisJobService::wait_for_change(const std::string& id, std::uint64_t seen,
                                                   std::chrono::milliseconds timeout) {
  const auto deadline = Steady::now() + timeout;
  auto c = pool_.acquire();
  for (;;) {
    api::JobLookup now;
    try {
      now = fetch_status(*c, id);
    } catch (const std::exception&) {
      // Redis is away: keep the stream open on what we last knew; it resumes when Redis is back.
      std::this_thread::sleep_until(std::min(deadline, Steady::now() + std::chrono::milliseconds(200)));
      std::lock_guard lock(mu_);
      auto it = last_status_.find(id);
      if (it == last_status_.end()) return {api::Lookup::unknown, std::nullopt};
      if (Steady::now() < deadline) continue;
      return {api::Lookup::found, it->second};
    }
    if (now.status) now.status->id = id;
    if (now.lookup != api::Lookup::found || !now.status) return now;
    if (now.status->version > seen || Steady::now() >= deadline) return now;
    std::this_thread::sleep_until(std::min(deadline, Steady::now() + kStatusPoll));
  }
}

void RedisJobService::set_diff(const std::string& id, std::string png) {
  auto c = pool_.acquire();
  const auto ttl = std::max<long long>(1000, std::chrono::duration_cast<std::chrono::milliseconds>(queue_.max_result_age).count());
  const RedisReply r = c->command({"SET", k("diff:" + id), png, "PX", std::to_string(ttl)});
  if (r.is_error()) unavailable(r);
}

std::optional<std::string> RedisJobService::diff(const std::string& id) {
  auto c = pool_.acquire();
  RedisReply r = c->command({"GET", k("diff:" + id)});
  if (r.is_error()) unavailable(r);
  if (r.is_nil()) return std::nullopt;
  return std::move(r.str);
}

api::QueueStats RedisJobService::stats() {
  {
    std::lock_guard lock(mu_);
    if (stats_at_ != Steady::time_point{} && Steady::now() - stats_at_ < std::chrono::milliseconds(500)) {
      return stats_cache_;
    }
  }
  auto c = pool_.acquire();
  const RedisReply r = eval(*c, lua::kStats, {});
  if (r.is_error()) unavailable(r);
  api::QueueStats s;
  auto n = [&](std::size_t i) { return static_cast<std::uint64_t>(std::max<long long>(0, to_int(r.at(i)).value_or(0))); };
  s.queued = n(0);
  s.running = n(1);
  s.succeeded = n(2);
  s.failed = n(3);
  s.cancelled = n(4);
  s.queue_depth = n(5);
  s.retained_bytes = n(6);
  s.queue_capacity = queue_.queue_capacity;
  std::lock_guard lock(mu_);
  s.rays_total = rays_total_;
  s.renders_total = renders_total_;
  s.shared_total = shared_total_;
  s.render_seconds_counts = seconds_counts_;
  s.render_seconds_sum = seconds_sum_;
  stats_cache_ = s;
  stats_at_ = Steady::now();
  return s;
}

// ---- submitting and stopping ------------------------------------------------

api::SubmitResult RedisJobService::submit(api::SubmitRequest req) {
  api::SubmitResult out;
  if (draining() || stopping_.load()) {
    out.outcome = api::SubmitOutcome::shutting_down;
    return out;
  }
  const TileGeometry geo = tiling(req.scene);
  const std::string id = "j" + new_id();
  const std::string new_rid = "r" + new_id();
  std::string scene_json = api::encode_json_scene(req.scene).dump();
  const std::string dlc = options_field(req.options, req.scene.samples);
  const std::string integrator(integrator_name(req.scene.integrator));
  const auto created = now_ms();
  auto c = pool_.acquire();
  const RedisReply r = eval(*c, lua::kSubmit,
                            {id, new_rid, req.key, std::to_string(created), warnings_json(req.warnings),
                             std::to_string(queue_.queue_capacity), scene_json, dlc, integrator,
                             std::to_string(geo.width), std::to_string(geo.height), std::to_string(geo.tile_w),
                             std::to_string(geo.tile_h), std::to_string(geo.cols), std::to_string(geo.rows),
                             process_id_, std::to_string(config_.lease.count())});
  if (r.is_error()) unavailable(r);
  if (r.at(0).text() == "full") {
    out.outcome = api::SubmitOutcome::queue_full;
    const auto depth = to_int(r.at(1)).value_or(1);
    out.retry_after_s = static_cast<int>(std::clamp<long long>(depth / std::max(1, tile_threads() + 1), 1, 60));
    return out;
  }
  const std::string rid = r.at(1).text();
  const bool shared = to_int(r.at(2)).value_or(0) == 1;
  if (!shared) {
    auto o = std::make_shared<Owned>();
    o->rid = rid;
    o->key = req.key;
    o->scene_json = std::move(scene_json);
    o->dlc = dlc;
    o->integrator = req.scene.integrator;
    o->geo = geo;
    o->lease_renewed = Steady::now();
    std::lock_guard lock(mu_);
    owned_[rid] = std::move(o);
  } else {
    std::lock_guard lock(mu_);
    ++shared_total_;
  }
  owner_wake_.notify_all();
  if (static_cast<std::size_t>(to_int(r.at(3)).value_or(0)) > queue_.max_jobs) {
    eval(*c, lua::kTrim, {std::to_string(queue_.max_jobs), std::to_string(kGoneTtlS)});
  }
  api::JobLookup st = fetch_status(*c, id);
  if (!st.status) throw std::runtime_error("job " + id + " vanished right after it was submitted");
  st.status->id = id;
  out.status = st.status;
  log({{"event", "job"}, {"job", id}, {"state", api::to_string(st.status->state)}, {"key", req.key.substr(0, 16)},
       {"shared", shared}, {"width", geo.width}, {"height", geo.height}, {"render", rid}, {"tiles", geo.count()}});
  return out;
}

bool RedisJobService::wait_idle(Steady::time_point deadline) {
  for (;;) {
    {
      std::lock_guard lock(mu_);
      if (owned_.empty()) return true;
    }
    if (Steady::now() >= deadline) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
}

void RedisJobService::cancel_all_and_stop() {
  const bool first = !stopping_.load();
  begin_drain();
  stopping_.store(true);
  owner_wake_.notify_all();
  // Tiles in progress may finish (they take ~tile_target) before being cut short.
  const auto grace = Steady::now() + std::max(config_.tile_target * 20, std::chrono::milliseconds(1000));
  while (live_tile_threads_.load() > 0 && Steady::now() < grace) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  cut_tiles_.store(true);
  for (auto& t : tile_threads_) {
    if (t.joinable()) t.join();
  }
  tile_threads_.clear();
  {
    std::lock_guard lock(in_flight_mu_);
    heartbeat_stop_.store(true);
  }
  heartbeat_wake_.notify_all();
  if (heartbeat_thread_.joinable()) heartbeat_thread_.join();
  if (owner_thread_.joinable()) owner_thread_.join();
  if (first && tiles_rendered_.load() > 0) {
    // What the Redis path cost per tile beyond rendering it (scripts/bench_redis.sh reads this).
    const double tiles = static_cast<double>(tiles_rendered_.load());
    const double render_ms = static_cast<double>(render_ns_.load()) / 1e6;
    const double loop_ms = static_cast<double>(loop_ns_.load()) / 1e6;
    log({{"event", "tile_stats"}, {"tiles", tiles_rendered_.load()}, {"render_ms", render_ms},
         {"overhead_ms_per_tile", std::max(0.0, loop_ms - render_ms) / tiles}});
  }
}

}  // namespace rt::server
