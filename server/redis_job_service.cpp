#include "server/redis_job_service.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <ctime>
#include <random>

#include "api/scene_json.h"
#include "core/image_io.h"
#include "core/renderer.h"
#include "core/world.h"
#include "server/redis_lua.h"

namespace rt::server {

using api::JobState;
using Steady = std::chrono::steady_clock;
using Args = std::vector<std::string>;

namespace {

constexpr const char* kGroup = "workers";
constexpr int kMaxTiles = 4096;                     // per render: bounds the submit script and the stream
constexpr int kGoneTtlS = 86400;                    // a trimmed job id answers 410 this long
constexpr std::chrono::milliseconds kPoll{20};      // how often the assembler looks at its renders
constexpr std::chrono::milliseconds kStatusPoll{50};  // wait_for_change's polling of the job hash
constexpr std::size_t kMaxContexts = 8;             // renders a process keeps a World of
constexpr std::size_t kResultCacheBytes = std::size_t{256} << 20;
constexpr double kDefaultNsPerUnit = 20.0;          // cost_units() -> ns on a 2020s x86 core, until measured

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

std::int64_t now_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(api::Clock::now().time_since_epoch()).count();
}

api::Clock::time_point from_ms(long long ms) {
  return api::Clock::time_point(std::chrono::duration_cast<api::Clock::duration>(std::chrono::milliseconds(ms)));
}

std::optional<long long> to_int(const RedisReply& r) { return r.as_int(); }

std::string warnings_json(const std::vector<api::SceneIssue>& w) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& i : w) a.push_back({i.line, i.pointer, i.message});
  return a.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::vector<api::SceneIssue> warnings_from(const std::string& s) {
  std::vector<api::SceneIssue> out;
  const auto j = nlohmann::json::parse(s, nullptr, false);
  if (!j.is_array()) return out;
  for (const auto& e : j) {
    if (!e.is_array() || e.size() != 3) continue;
    api::SceneIssue i;
    i.line = e[0].is_number_integer() ? e[0].get<int>() : 0;
    i.pointer = e[1].is_string() ? e[1].get<std::string>() : "";
    i.message = e[2].is_string() ? e[2].get<std::string>() : "";
    out.push_back(std::move(i));
  }
  return out;
}

double thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e9 + static_cast<double>(ts.tv_nsec);
}

bool is_noscript(const RedisReply& r) { return r.type == RedisReply::Type::error && r.str.rfind("NOSCRIPT", 0) == 0; }

std::string hostname() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "host";
  return buf;
}

// Permissive limits for decoding a scene a server already accepted under its own limits.
api::DecodeOptions trusted_decode() {
  api::DecodeOptions o;
  o.limits.max_width = o.limits.max_height = 1 << 20;
  o.limits.max_pixels = std::int64_t{1} << 40;
  o.limits.max_ray_depth = 1 << 20;
  o.limits.max_objects = o.limits.max_lights = std::int64_t{1} << 40;
  return o;
}

}  // namespace

struct RedisJobService::RenderContext {
  std::string rid;
  Scene scene;
  std::unique_ptr<World> world;  // refers to `scene`: the context never moves (held by shared_ptr)
  RenderOptions options;
  TileGeometry geo;
  double units = 1.0;  // cost_units(scene)
};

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

double RedisJobService::cost_units(const Scene& s) {
  // The shape of a pixel's cost: each level of depth a path may reach costs
  // a nearest-hit query and a shadow query per light, each growing with the
  // log of the object count (BVH depth); dielectrics split paths in two, so
  // their share of the objects makes depth count more. The nanoseconds per
  // unit are measured by the workers (calib_ns_); this only has to rank
  // scenes to within a factor of 2 or so (docs/SCALE_OUT.md).
  const double objects = static_cast<double>(s.objects.size());
  const double bvh = 1.0 + std::log2(1.0 + objects) / 4.0;
  if (s.integrator == Integrator::flat) return bvh;
  const double depth = std::clamp(s.ray_depth, 1, 16);
  const double lights = static_cast<double>(std::max<std::size_t>(1, s.lights.size()));
  const auto dielectrics = std::count_if(s.objects.begin(), s.objects.end(),
                                         [](const Object& o) { return o.material == Material::dielectric; });
  const double split = objects > 0 ? static_cast<double>(dielectrics) / objects : 0.0;
  return depth * (1.0 + split * depth / 2.0) * (1.0 + 0.5 * lights) * bvh;
}

RedisJobService::TileGeometry RedisJobService::tiling(const Scene& s) const {
  const double calibrated = calib_ns_.load();
  const double ns = (calibrated > 0.0 ? calibrated : kDefaultNsPerUnit) * cost_units(s);
  const double target_ns = static_cast<double>(config_.tile_target.count()) * 1e6;
  const std::int64_t pixels = static_cast<std::int64_t>(s.width) * s.height;
  std::int64_t per_tile = std::max<std::int64_t>(256, static_cast<std::int64_t>(target_ns / ns));
  per_tile = std::max<std::int64_t>(per_tile, (pixels + kMaxTiles - 1) / kMaxTiles);
  TileGeometry g;
  g.width = s.width;
  g.height = s.height;
  // Bands of whole rows when a row is cheap enough (contiguous copies), else pieces of a row.
  g.tile_w = static_cast<int>(std::min<std::int64_t>(s.width, per_tile));
  g.tile_h = static_cast<int>(std::clamp<std::int64_t>(per_tile / g.tile_w, 1, s.height));
  g.cols = (s.width + g.tile_w - 1) / g.tile_w;
  g.rows = (s.height + g.tile_h - 1) / g.tile_h;
  return g;
}

bool RedisJobService::check_epoch(RedisClient& c) {
  std::string fresh = std::to_string(id_salt_) + "-" + std::to_string(now_ms());
  auto r = c.pipeline({{"SET", k("epoch"), fresh, "NX"}, {"GET", k("epoch")}});
  if (r[1].is_error() || r[1].is_nil()) return false;
  std::lock_guard lock(mu_);
  const bool lost = !epoch_.empty() && r[1].str != epoch_;
  epoch_ = r[1].str;
  if (lost) {
    for (auto& [rid, o] : owned_) o->needs_restore = true;
  }
  return lost;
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
  if (render_missing && !cancelled) {
    // A record whose render is gone (trimmed, or lost with Redis's data): nothing to serve.
    s.state = JobState::failed;
    s.error = api::JobError{"/problems/internal", "Render lost", "the shared job store no longer holds this job's render"};
  }
  lookup = (deleted || render_missing || (evicted && !cancelled)) ? api::Lookup::gone : api::Lookup::found;
  return s;
}

api::StatusLookup RedisJobService::fetch_status(RedisClient& c, const std::string& id) {
  const RedisReply r = eval(c, lua::kStatus, {id});
  if (r.is_error()) unavailable(r);
  api::StatusLookup out;
  out.status = parse_status(r, out.lookup);
  if (out.status) {
    out.status->id = id;
    std::lock_guard lock(mu_);
    if (last_status_.size() > 10000) last_status_.clear();
    last_status_[id] = *out.status;
  }
  return out;
}

api::StatusLookup RedisJobService::status(const std::string& id) {
  auto c = pool_.acquire();
  return fetch_status(*c, id);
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

api::StatusLookup RedisJobService::cancel(const std::string& id) {
  auto c = pool_.acquire();
  const RedisReply r = eval(*c, lua::kCancel, {id, std::to_string(now_ms())});
  if (r.is_error()) unavailable(r);
  api::StatusLookup out = fetch_status(*c, id);
  if (out.status) out.status->id = id;
  const std::string what = r.text();
  if (what == "deleted" || what == "cancelled" || what == "over") {
    if (out.status) out.lookup = api::Lookup::found;
    if (what != "over") log({{"event", "job"}, {"job", id}, {"state", what}});
  }
  return out;
}

std::shared_ptr<const api::RenderResult> RedisJobService::fetch_result(RedisClient& c, const std::string& rid,
                                                                        Integrator integrator, const TileGeometry& g) {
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
  res->hdr.rgb.resize(static_cast<std::size_t>(g.width) * g.height * 3, 0.0f);
  std::string error;
  const TileRead read =
      read_tiles(c, k("result:" + rid + ":hdr"), g, 3 * sizeof(float), reinterpret_cast<char*>(res->hdr.rgb.data()), error);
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

api::ResultLookup RedisJobService::result(const std::string& id) {
  auto c = pool_.acquire();
  const RedisReply r = eval(*c, lua::kStatus, {id});
  if (r.is_error()) unavailable(r);
  api::ResultLookup out;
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
  const Integrator integrator = rd.at(15).text() == "flat" ? Integrator::flat : Integrator::whitted;
  TileGeometry g;
  g.width = out.status->width;
  g.height = out.status->height;
  g.tile_w = static_cast<int>(to_int(rd.at(16)).value_or(1));
  g.tile_h = static_cast<int>(to_int(rd.at(17)).value_or(1));
  g.cols = static_cast<int>(to_int(rd.at(18)).value_or(0));
  g.rows = static_cast<int>(to_int(rd.at(19)).value_or(0));
  out.result = fetch_result(*c, rid, integrator, g);
  out.lookup = out.result ? api::Lookup::found : api::Lookup::gone;
  return out;
}

api::PreviewLookup RedisJobService::preview(const std::string& id) {
  api::ResultLookup r = result(id);
  api::PreviewLookup out;
  out.lookup = r.lookup;
  out.status = std::move(r.status);
  if (r.result) {
    auto p = std::make_shared<api::Preview>();
    p->png = std::shared_ptr<const std::string>(r.result, &r.result->png);
    p->pass = out.status->passes;
    p->samples = out.status->samples;
    out.preview = std::move(p);
  }
  return out;
}

api::StatusLookup RedisJobService::wait_for_change(const std::string& id, std::uint64_t seen,
                                                   std::chrono::milliseconds timeout) {
  const auto deadline = Steady::now() + timeout;
  auto c = pool_.acquire();
  for (;;) {
    api::StatusLookup now;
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
  if (draining_.load() || stopping_.load()) {
    out.outcome = api::SubmitOutcome::shutting_down;
    return out;
  }
  const TileGeometry geo = tiling(req.scene);
  const std::string id = "j" + new_id();
  const std::string new_rid = "r" + new_id();
  std::string scene_json = api::encode_json_scene(req.scene).dump();
  const std::string dlc = req.options.depth_limit_color == DepthLimitColor::black ? "black" : "background";
  const std::string integrator = req.scene.integrator == Integrator::flat ? "flat" : "whitted";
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
  api::StatusLookup st = fetch_status(*c, id);
  if (!st.status) throw std::runtime_error("job " + id + " vanished right after it was submitted");
  st.status->id = id;
  out.status = st.status;
  log({{"event", "job"}, {"job", id}, {"state", api::to_string(st.status->state)}, {"key", req.key.substr(0, 16)},
       {"shared", shared}, {"width", geo.width}, {"height", geo.height}, {"render", rid}, {"tiles", geo.count()}});
  return out;
}

void RedisJobService::begin_drain() { draining_.store(true); }

bool RedisJobService::draining() const { return draining_.load(); }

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
  draining_.store(true);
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

// ---- tile workers -----------------------------------------------------------

std::shared_ptr<RedisJobService::RenderContext> RedisJobService::context(RedisClient& c, const std::string& rid) {
  {
    std::lock_guard lock(ctx_mu_);
    for (const auto& x : contexts_) {
      if (x->rid == rid) return x;
    }
  }
  const RedisReply r = c.command({"HMGET", k("render:" + rid), "scene", "dlc", "width", "height", "tw", "th", "cols", "rows"});
  if (r.is_error() || r.at(0).is_nil()) return nullptr;  // over (the scene is dropped then) or gone
  auto ctx = std::make_shared<RenderContext>();
  ctx->rid = rid;
  api::SceneDecode d = api::decode_json_scene(r.at(0).str, trusted_decode());
  if (!d.ok()) {
    fail_render(c, rid, "a worker could not decode the render's scene: " +
                            (d.errors.empty() ? std::string("unknown error") : api::describe(d.errors.front())));
    return nullptr;
  }
  ctx->scene = std::move(*d.scene);
  ctx->options.depth_limit_color = r.at(1).text() == "black" ? DepthLimitColor::black : DepthLimitColor::background;
  ctx->options.threads = 1;
  ctx->geo.width = static_cast<int>(to_int(r.at(2)).value_or(0));
  ctx->geo.height = static_cast<int>(to_int(r.at(3)).value_or(0));
  ctx->geo.tile_w = static_cast<int>(to_int(r.at(4)).value_or(1));
  ctx->geo.tile_h = static_cast<int>(to_int(r.at(5)).value_or(1));
  ctx->geo.cols = static_cast<int>(to_int(r.at(6)).value_or(0));
  ctx->geo.rows = static_cast<int>(to_int(r.at(7)).value_or(0));
  ctx->units = cost_units(ctx->scene);
  ctx->world = std::make_unique<World>(ctx->scene);
  std::lock_guard lock(ctx_mu_);
  for (const auto& x : contexts_) {
    if (x->rid == rid) return x;  // another thread built it meanwhile
  }
  contexts_.push_back(ctx);
  if (contexts_.size() > kMaxContexts) contexts_.erase(contexts_.begin());
  return ctx;
}

void RedisJobService::ack(RedisClient& c, const std::string& entry_id) {
  c.pipeline({{"XACK", k("tiles"), kGroup, entry_id}, {"XDEL", k("tiles"), entry_id}});
}

void RedisJobService::fail_render(RedisClient& c, const std::string& rid, const std::string& detail,
                                  const std::string& entry_id, const std::string& type, const std::string& title) {
  const RedisReply r = eval(c, lua::kFail, {rid, std::to_string(now_ms()), detail, entry_id, type, title});
  if (!r.is_error() && (r.text() == "queued" || r.text() == "running")) {
    log({{"event", "render"}, {"render", rid}, {"state", "failed"}, {"error", detail}});
  }
}

bool RedisJobService::handle_tile(RedisClient& c, const std::string& consumer, const std::string& entry_id,
                                  const std::string& rid, int tile, bool reclaimed) {
  if (reclaimed) {
    // XAUTOCLAIM counted this delivery; past the limit the tile fails its job.
    const RedisReply p = c.command({"XPENDING", k("tiles"), kGroup, entry_id, entry_id, "1"});
    const auto deliveries = to_int(p.at(0).at(3)).value_or(1);
    log({{"event", "tile_reclaimed"}, {"render", rid}, {"tile", tile}, {"deliveries", deliveries},
         {"consumer", consumer}});
    if (deliveries > config_.max_deliveries) {
      const std::string detail = "tile " + std::to_string(tile) + " of this render was delivered to workers " +
                                 std::to_string(deliveries - 1) + " time(s) and no worker finished it: each " +
                                 "stopped while rendering it (crashed or was killed); the limit is " +
                                 std::to_string(config_.max_deliveries) + " (--max-deliveries)";
      fail_render(c, rid, detail, entry_id);
      return true;
    }
  }
  auto ctx = context(c, rid);
  if (!ctx) {
    ack(c, entry_id);  // the render is over or gone: nothing to do for its tiles
    return true;
  }
  const RedisReply begin = eval(c, lua::kTileBegin, {rid, std::to_string(now_ms())});
  if (begin.io_failed()) return false;
  if (begin.text() != "running") {
    ack(c, entry_id);
    return true;
  }
  const TileGeometry& g = ctx->geo;
  if (tile < 0 || tile >= g.count()) {
    fail_render(c, rid, "tile index " + std::to_string(tile) + " out of range", entry_id);
    return true;
  }
  PixelRect rect;
  rect.x0 = (tile % g.cols) * g.tile_w;
  rect.y0 = (tile / g.cols) * g.tile_h;
  rect.x1 = std::min(rect.x0 + g.tile_w, g.width);
  rect.y1 = std::min(rect.y0 + g.tile_h, g.height);
  const int w = rect.x1 - rect.x0;
  const int h = rect.y1 - rect.y0;
  std::string pixels(static_cast<std::size_t>(w) * h * 3 * sizeof(float), '\0');
  std::string ldr(static_cast<std::size_t>(w) * h * 3, '\0');
  // At shutdown a tile still running after a grace period is cut short: it
  // stays pending and is reclaimed elsewhere.
  std::optional<InFlight> busy;
  busy.emplace(*this, consumer, entry_id);
  RectStats rs;
  double sample = 0.0;  // ns per cost unit of this tile, for tile sizing
  Steady::duration render_wall{};
  try {
    std::vector<float> buf(static_cast<std::size_t>(w) * h * 3);
    // CPU time, not wall time: a worker sharing its core with others must
    // not make the cluster cut every tile smaller.
    const double cpu0 = thread_cpu_ns();
    const auto t0 = Steady::now();
    // All of the tile's samples, then their mean (core/renderer.h: the same
    // floats as render()).
    const int samples = std::max(1, ctx->scene.samples);
    rs = render_rect(*ctx->world, ctx->options, rect, SampleRange{0, samples}, buf.data(),
                     static_cast<std::size_t>(w) * 3, &cut_tiles_);
    if (samples > 1) {
      for (float& v : buf) v /= static_cast<float>(samples);
    }
    render_wall = Steady::now() - t0;
    sample = std::clamp((thread_cpu_ns() - cpu0) / (static_cast<double>(w) * h * ctx->units), 0.1, 1e6);
    std::memcpy(pixels.data(), buf.data(), pixels.size());
    for (std::size_t i = 0; i < buf.size(); ++i) ldr[i] = static_cast<char>(encode_channel(buf[i], ctx->scene.integrator));
  } catch (const std::exception& e) {
    fail_render(c, rid, std::string("rendering a tile failed: ") + e.what(), entry_id);
    return true;
  }
  busy.reset();
  if (rs.cancelled) return true;
  // Handing the tile back is idempotent (HSETNX, XACK): retry through a Redis hiccup.
  const auto give_up = Steady::now() + std::max(config_.claim_idle * 2, std::chrono::milliseconds(10000));
  const InFlight keep(*this, consumer, entry_id);  // still ours while we hand it back
  for (;;) {
    const RedisReply done = eval(c, lua::kTileDone,
                                {rid, std::to_string(tile), pixels, ldr, std::to_string(rs.rays), entry_id, std::to_string(sample)});
    if (!done.io_failed()) break;
    if (stopping_.load() || Steady::now() >= give_up) return false;
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  tiles_rendered_.fetch_add(1);
  render_ns_.fetch_add(static_cast<std::uint64_t>(std::chrono::duration_cast<std::chrono::nanoseconds>(render_wall).count()));
  return true;
}

RedisJobService::InFlight::InFlight(RedisJobService& s, const std::string& consumer, const std::string& entry_id)
    : service(s), key(consumer + "\n" + entry_id) {
  std::lock_guard lock(service.in_flight_mu_);
  service.in_flight_[key] = {consumer, entry_id};
}

RedisJobService::InFlight::~InFlight() {
  std::lock_guard lock(service.in_flight_mu_);
  service.in_flight_.erase(key);
}

void RedisJobService::heartbeat_loop() {
  // A tile being rendered must not look abandoned, however long it takes:
  // XCLAIM to its own consumer resets its idle time (JUSTID: without counting
  // a delivery). Only the tiles of dead processes go idle past claim_idle.
  RedisClient c(pool_.endpoint(), config_.io_timeout);
  const auto every = std::clamp(config_.claim_idle / 4, std::chrono::milliseconds(5), std::chrono::milliseconds(1000));
  while (!heartbeat_stop_.load()) {
    {
      std::unique_lock lock(in_flight_mu_);
      heartbeat_wake_.wait_for(lock, every, [&] { return heartbeat_stop_.load(); });
    }
    std::vector<Args> cmds;
    {
      std::lock_guard lock(in_flight_mu_);
      for (const auto& [key, e] : in_flight_) cmds.push_back({"XCLAIM", k("tiles"), kGroup, e.first, "0", e.second, "JUSTID"});
    }
    if (!cmds.empty()) c.pipeline(cmds);
  }
}

void RedisJobService::tile_loop(int index) {
  ++live_tile_threads_;
  struct Leave {
    std::atomic<int>& n;
    ~Leave() { --n; }
  } leave{live_tile_threads_};
  RedisClient c(pool_.endpoint(), config_.io_timeout);
  const std::string consumer = process_id_ + "#" + std::to_string(index);
  const std::string stream = k("tiles");
  const std::string idle_ms = std::to_string(config_.claim_idle.count());
  const std::string block_ms = std::to_string(std::clamp<long long>(config_.claim_idle.count() / 4, 20, 500));
  const auto claim_every = std::clamp(config_.claim_idle / 4, std::chrono::milliseconds(20), std::chrono::milliseconds(1000));
  std::uint64_t group_for = 0;  // the connection the group was last ensured on
  auto next_claim = Steady::now();
  // Entries: [id, [field, value, ...]] -> (id, rid, tile)
  auto parse_entry = [](const RedisReply& e, std::string& id, std::string& rid, int& tile) {
    id = e.at(0).text();
    const RedisReply& f = e.at(1);
    tile = -1;
    for (std::size_t i = 0; i + 1 < f.size(); i += 2) {
      if (f.at(i).text() == "r") rid = f.at(i + 1).text();
      if (f.at(i).text() == "t") tile = static_cast<int>(f.at(i + 1).as_int().value_or(-1));
    }
    return !id.empty() && !rid.empty();
  };
  while (!stopping_.load()) {
    if (!c.ensure_connected()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      continue;
    }
    if (group_for != c.connections()) {
      // A new connection may be to a restarted Redis that lost the group.
      const RedisReply g = c.command({"XGROUP", "CREATE", stream, kGroup, "0", "MKSTREAM"});
      if (g.is_error() && g.str.rfind("BUSYGROUP", 0) != 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(100));
        continue;
      }
      group_for = c.connections();
    }
    std::string id, rid;
    int tile = -1;
    if (Steady::now() >= next_claim) {
      next_claim = Steady::now() + claim_every;
      const RedisReply r = c.command({"XAUTOCLAIM", stream, kGroup, consumer, idle_ms, "0-0", "COUNT", "1"});
      if (r.is_array() && r.at(1).size() > 0 && parse_entry(r.at(1).at(0), id, rid, tile)) {
        handle_tile(c, consumer, id, rid, tile, true);
        next_claim = Steady::now();  // there may be more
        continue;
      }
      if (r.type == RedisReply::Type::error && r.str.rfind("NOGROUP", 0) == 0) group_for = 0;
    }
    const RedisReply r = c.command({"XREADGROUP", "GROUP", kGroup, consumer, "COUNT", "1", "BLOCK", block_ms,
                                    "STREAMS", stream, ">"});
    const auto t_read = Steady::now();
    if (r.io_failed()) {
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      continue;
    }
    if (r.type == RedisReply::Type::error) {
      if (r.str.rfind("NOGROUP", 0) == 0) group_for = 0;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
      continue;
    }
    if (r.is_nil() || r.size() == 0) continue;  // BLOCK timed out
    const RedisReply& entries = r.at(0).at(1);
    for (const auto& e : entries.elements) {
      if (parse_entry(e, id, rid, tile)) handle_tile(c, consumer, id, rid, tile, false);
      else if (!id.empty()) ack(c, id);
    }
    // Wall time of starting, rendering and handing back a tile (the stop log
    // subtracts the rendering; XREADGROUP is left out, as it includes waiting for work).
    loop_ns_.fetch_add(static_cast<std::uint64_t>(
        std::chrono::duration_cast<std::chrono::nanoseconds>(Steady::now() - t_read).count()));
  }
  // Leave the group tidy, unless a tile cut short is still pending on this consumer.
  const RedisReply p = c.command({"XPENDING", stream, kGroup, "-", "+", "1", consumer});
  if (p.is_array() && p.size() == 0) c.command({"XGROUP", "DELCONSUMER", stream, kGroup, consumer});
}

// ---- assembling -------------------------------------------------------------

void RedisJobService::owner_loop() {
  RedisClient c(pool_.endpoint(), config_.io_timeout);
  const auto renew_every = std::max(config_.lease / 3, std::chrono::milliseconds(50));
  const auto takeover_every = std::max(config_.lease / 2, std::chrono::milliseconds(100));
  auto next_renew = Steady::now() + renew_every;
  auto next_takeover = Steady::now();
  auto next_maintenance = Steady::now();
  while (!stopping_.load()) {
    {
      std::unique_lock lock(mu_);
      owner_wake_.wait_for(lock, kPoll, [&] { return stopping_.load(); });
    }
    if (stopping_.load()) break;
    if (!c.ensure_connected()) continue;
    poll_owned(c);
    const auto now = Steady::now();
    if (now >= next_renew) {
      next_renew = now + renew_every;
      renew_leases(c);
    }
    if (now >= next_takeover) {
      next_takeover = now + takeover_every;
      if (!draining_.load()) take_over(c);
    }
    if (now >= next_maintenance) {
      next_maintenance = now + std::chrono::seconds(1);
      maintenance(c);
    }
  }
  // Hand the leases back: another process takes the renders over at once.
  std::vector<std::string> rids;
  {
    std::lock_guard lock(mu_);
    for (const auto& [rid, o] : owned_) rids.push_back(rid);
    owned_.clear();
  }
  for (const auto& rid : rids) {
    eval(c, lua::kRelease, {rid, process_id_});
    log({{"event", "render"}, {"render", rid}, {"state", "handed_over"}});
  }
}

void RedisJobService::poll_owned(RedisClient& c) {
  std::vector<std::shared_ptr<Owned>> owned;
  {
    std::lock_guard lock(mu_);
    for (const auto& [rid, o] : owned_) owned.push_back(o);
  }
  if (owned.empty()) return;
  std::vector<Args> cmds;
  for (const auto& o : owned) {
    cmds.push_back({"HMGET", k("render:" + o->rid), "state", "done", "total", "version", "started_ms"});
  }
  const long long limit_ms = std::chrono::duration_cast<std::chrono::milliseconds>(queue_.max_render_time).count();
  auto replies = c.pipeline(cmds);
  bool epoch_checked = false;
  for (std::size_t i = 0; i < owned.size(); ++i) {
    Owned& o = *owned[i];
    const RedisReply& r = replies[i];
    if (r.is_error()) return;  // Redis away: look again next time
    auto drop = [&] {
      std::lock_guard lock(mu_);
      owned_.erase(o.rid);
    };
    if (r.at(0).is_nil()) {
      // An active render is deleted only with Redis's data (a restart without
      // persistence): the changed epoch says so, and then we re-create it.
      if (!epoch_checked) {
        epoch_checked = true;
        check_epoch(c);
      }
      if (o.needs_restore) restore(c, o);
      else drop();
      continue;
    }
    o.version = static_cast<std::uint64_t>(to_int(r.at(3)).value_or(static_cast<long long>(o.version)));
    const std::string state = r.at(0).text();
    if (state != "queued" && state != "running") {
      drop();
      continue;
    }
    if (state == "running" && r.at(1).text() == r.at(2).text()) {
      assemble(c, o);
    } else if (state == "running" && limit_ms > 0 && now_ms() - to_int(r.at(4)).value_or(now_ms()) > limit_ms) {
      // As the in-process watchdog: a scene can ask for more rays than any deadline allows.
      fail_render(c, o.rid,
                  "the render ran longer than the limit of " + std::to_string(queue_.max_render_time.count()) +
                      " s and was stopped",
                  "", "/problems/render-time-limit", "Render time limit exceeded");
    }
  }
  // Keep a copy of each render's job records for restore().
  const auto now = Steady::now();
  for (const auto& o : owned) {
    if (now < o->next_jobs_refresh) continue;
    o->next_jobs_refresh = now + std::chrono::seconds(1);
    const RedisReply ids = c.command({"SMEMBERS", k("jobsof:" + o->rid)});
    if (!ids.is_array()) continue;
    std::vector<Args> gets;
    for (const auto& id : ids.elements) gets.push_back({"HGETALL", k("job:" + id.str)});
    auto jobs = c.pipeline(gets);
    for (std::size_t i = 0; i < jobs.size(); ++i) {
      if (!jobs[i].is_array() || jobs[i].size() == 0) continue;
      auto& fields = o->jobs[ids.elements[i].str];
      fields.clear();
      for (std::size_t f = 0; f + 1 < jobs[i].size(); f += 2) fields[jobs[i].at(f).str] = jobs[i].at(f + 1).str;
    }
  }
}

void RedisJobService::renew_leases(RedisClient& c) {
  std::vector<std::shared_ptr<Owned>> owned;
  {
    std::lock_guard lock(mu_);
    for (const auto& [rid, o] : owned_) owned.push_back(o);
  }
  for (const auto& o : owned) {
    const RedisReply r = eval(c, lua::kRenew, {o->rid, process_id_, std::to_string(config_.lease.count())});
    if (r.io_failed()) return;
    // -1: the render hash is missing; poll_owned() decides whether to re-create it.
    if (to_int(r).value_or(1) == 0) {
      // Another process holds it (we stalled past the lease), or the render is over.
      std::lock_guard lock(mu_);
      owned_.erase(o->rid);
      continue;
    }
    o->lease_renewed = Steady::now();
  }
}

void RedisJobService::take_over(RedisClient& c) {
  const RedisReply active = c.command({"SMEMBERS", k("active")});
  if (!active.is_array() || active.size() == 0) return;
  std::vector<std::string> candidates;
  {
    std::lock_guard lock(mu_);
    for (const auto& rid : active.elements) {
      if (!owned_.count(rid.str)) candidates.push_back(rid.str);
    }
  }
  if (candidates.empty()) return;
  std::vector<Args> cmds;
  const std::string lease_ms = std::to_string(config_.lease.count());
  for (const auto& rid : candidates) cmds.push_back({"SET", k("lease:" + rid), process_id_, "NX", "PX", lease_ms});
  auto replies = c.pipeline(cmds);
  for (std::size_t i = 0; i < candidates.size(); ++i) {
    if (replies[i].type == RedisReply::Type::status && replies[i].str == "OK") adopt(c, candidates[i]);
  }
}

bool RedisJobService::adopt(RedisClient& c, const std::string& rid) {
  const RedisReply r = c.command({"HMGET", k("render:" + rid), "state", "key", "scene", "dlc", "integrator", "width",
                                  "height", "tw", "th", "cols", "rows", "version", "owner"});
  const std::string state = r.at(0).text();
  if (r.is_error() || (state != "queued" && state != "running")) {
    eval(c, lua::kRelease, {rid, process_id_});
    return false;
  }
  auto o = std::make_shared<Owned>();
  o->rid = rid;
  o->key = r.at(1).text();
  o->scene_json = r.at(2).text();
  o->dlc = r.at(3).text();
  o->integrator = r.at(4).text() == "flat" ? Integrator::flat : Integrator::whitted;
  o->geo.width = static_cast<int>(to_int(r.at(5)).value_or(0));
  o->geo.height = static_cast<int>(to_int(r.at(6)).value_or(0));
  o->geo.tile_w = static_cast<int>(to_int(r.at(7)).value_or(1));
  o->geo.tile_h = static_cast<int>(to_int(r.at(8)).value_or(1));
  o->geo.cols = static_cast<int>(to_int(r.at(9)).value_or(0));
  o->geo.rows = static_cast<int>(to_int(r.at(10)).value_or(0));
  o->version = static_cast<std::uint64_t>(to_int(r.at(11)).value_or(1));
  o->lease_renewed = Steady::now();
  c.command({"HSET", k("render:" + rid), "owner", process_id_});
  log({{"event", "render"}, {"render", rid}, {"state", "taken_over"}, {"from", r.at(12).text()}});
  std::lock_guard lock(mu_);
  owned_[rid] = std::move(o);
  return true;
}

void RedisJobService::restore(RedisClient& c, Owned& o) {
  nlohmann::json jobs = nlohmann::json::array();
  for (const auto& [id, fields] : o.jobs) jobs.push_back({{"id", id}, {"fields", fields}});
  const RedisReply r =
      eval(c, lua::kRestore,
           {o.rid, o.key, std::to_string(now_ms()), o.scene_json, o.dlc, o.integrator == Integrator::flat ? "flat" : "whitted",
            std::to_string(o.geo.width), std::to_string(o.geo.height), std::to_string(o.geo.tile_w),
            std::to_string(o.geo.tile_h), std::to_string(o.geo.cols), std::to_string(o.geo.rows), process_id_,
            std::to_string(config_.lease.count()), std::to_string(o.version + 1), jobs.dump()});
  if (r.io_failed()) return;
  o.needs_restore = false;
  log({{"event", "render"}, {"render", o.rid}, {"state", "restored"}, {"result", r.text()}, {"jobs", o.jobs.size()},
       {"detail", "Redis lost its data (restarted without persistence?): re-queued the render and its tiles"}});
  if (r.text() != "restored" && r.text() != "exists") {
    std::lock_guard lock(mu_);
    owned_.erase(o.rid);
  }
}

RedisJobService::TileRead RedisJobService::read_tiles(RedisClient& c, const std::string& key, const TileGeometry& g,
                                                      std::size_t pixel_bytes, char* dst, std::string& error) {
  // In chunks, so no reply holds more than a few MB.
  constexpr int kChunk = 64;
  const std::size_t row_bytes = static_cast<std::size_t>(g.width) * pixel_bytes;
  for (int first = 0; first < g.count(); first += kChunk) {
    Args cmd = {"HMGET", key};
    const int last = std::min(g.count(), first + kChunk);
    for (int t = first; t < last; ++t) cmd.push_back(std::to_string(t));
    const RedisReply r = c.command(cmd);
    if (r.is_error()) {
      error = r.str;
      return r.io_failed() ? TileRead::io_error : TileRead::bad;
    }
    for (int t = first; t < last; ++t) {
      const RedisReply& px = r.at(static_cast<std::size_t>(t - first));
      const int x0 = (t % g.cols) * g.tile_w, y0 = (t / g.cols) * g.tile_h;
      const int w = std::min(x0 + g.tile_w, g.width) - x0, h = std::min(y0 + g.tile_h, g.height) - y0;
      const std::size_t tile_row = static_cast<std::size_t>(w) * pixel_bytes;
      if (px.type != RedisReply::Type::string || px.str.size() != tile_row * static_cast<std::size_t>(h)) {
        error = "tile " + std::to_string(t) + " is missing or has the wrong size";
        return TileRead::bad;
      }
      for (int y = 0; y < h; ++y) {
        std::memcpy(dst + static_cast<std::size_t>(y0 + y) * row_bytes + static_cast<std::size_t>(x0) * pixel_bytes,
                    px.str.data() + static_cast<std::size_t>(y) * tile_row, tile_row);
      }
    }
  }
  return TileRead::ok;
}

void RedisJobService::assemble(RedisClient& c, Owned& o) {
  const auto t0 = Steady::now();
  const TileGeometry& g = o.geo;
  // The workers sent 8-bit tiles beside the float32 ones (to_8bit is per
  // channel): the PNG needs only those, and the float32 tiles never move again.
  Image8 ldr;
  ldr.width = g.width;
  ldr.height = g.height;
  ldr.rgb.assign(static_cast<std::size_t>(g.width) * g.height * 3, 0);
  std::string error;
  const TileRead read = read_tiles(c, k("ldr:" + o.rid), g, 3, reinterpret_cast<char*>(ldr.rgb.data()), error);
  if (read == TileRead::io_error) return;  // the next poll tries again
  if (read == TileRead::bad) {
    fail_render(c, o.rid, "assembling the image failed: " + error);
    return;
  }
  const std::string png = encode_png(ldr);
  const std::size_t bytes = ldr.rgb.size() * (1 + sizeof(float)) + png.size();  // as RenderResult::bytes()
  const auto age_ms = std::chrono::duration_cast<std::chrono::milliseconds>(queue_.max_result_age).count();
  // Keys outlive the retention age a little: eviction by age is the maintenance pass's job.
  const long long ttl = queue_.max_results == 0 || age_ms == 0 ? 0 : age_ms + 60000;
  const RedisReply r =
      eval(c, lua::kFinish,
           {o.rid, std::to_string(now_ms()), png, std::to_string(ttl), std::to_string(bytes),
            std::to_string(queue_.max_results), std::to_string(queue_.max_result_bytes), std::to_string(age_ms)});
  if (r.io_failed()) return;
  const std::string state = r.at(0).text();
  {
    std::lock_guard lock(mu_);
    owned_.erase(o.rid);
    if (state == "succeeded") {
      const double ms = static_cast<double>(to_int(r.at(1)).value_or(0));
      const auto rays = static_cast<std::uint64_t>(to_int(r.at(2)).value_or(0));
      ++renders_total_;
      rays_total_ += rays;
      const double secs = ms / 1000.0;
      std::size_t b = 0;
      while (b < std::size(api::kRenderSecondsBuckets) && secs > api::kRenderSecondsBuckets[b]) ++b;
      ++seconds_counts_[b];
      seconds_sum_ += secs;
    }
  }
  log({{"event", "render"}, {"render", o.rid}, {"key", o.key.substr(0, 16)}, {"state", state},
       {"render_ms", to_int(r.at(1)).value_or(0)}, {"rays", to_int(r.at(2)).value_or(0)}, {"tiles", g.count()},
       {"assemble_ms", std::chrono::duration<double, std::milli>(Steady::now() - t0).count()}});
}

void RedisJobService::sweep_consumers(RedisClient& c) {
  // Consumers of processes that died (kill -9 leaves them in the group):
  // once they hold no pending tile and have been idle an hour, forget them.
  const RedisReply r = c.command({"XINFO", "CONSUMERS", k("tiles"), kGroup});
  if (!r.is_array()) return;
  for (const auto& consumer : r.elements) {
    std::string name;
    long long pending = 1, idle = 0;
    for (std::size_t i = 0; i + 1 < consumer.size(); i += 2) {
      const std::string& f = consumer.at(i).text();
      if (f == "name") name = consumer.at(i + 1).text();
      else if (f == "pending") pending = consumer.at(i + 1).as_int().value_or(1);
      else if (f == "idle") idle = consumer.at(i + 1).as_int().value_or(0);
    }
    if (!name.empty() && pending == 0 && idle > 3600 * 1000) c.command({"XGROUP", "DELCONSUMER", k("tiles"), kGroup, name});
  }
}

void RedisJobService::maintenance(RedisClient& c) {
  if (Steady::now() >= next_sweep_) {
    next_sweep_ = Steady::now() + std::chrono::minutes(1);
    sweep_consumers(c);
  }
  if (const auto calib = c.command({"GET", k("calib")}); calib.type == RedisReply::Type::string) {
    const double v = std::strtod(calib.str.c_str(), nullptr);
    if (v > 0.0 && std::isfinite(v)) calib_ns_.store(v);
  }
  // Retention is the servers' setting (--retain-*): workers leave eviction to them.
  if (!config_.worker_only) {
    const auto age_ms = std::chrono::duration_cast<std::chrono::milliseconds>(queue_.max_result_age).count();
    eval(c, lua::kEvict, {std::to_string(now_ms()), std::to_string(queue_.max_results),
                          std::to_string(queue_.max_result_bytes), std::to_string(age_ms)});
  }
  // Forget results evicted elsewhere: a cached result must not outlive its retention.
  std::vector<std::string> rids;
  {
    std::lock_guard lock(results_mu_);
    for (const auto& [rid, r] : results_) rids.push_back(rid);
  }
  if (rids.empty()) return;
  std::vector<Args> cmds;
  for (const auto& rid : rids) cmds.push_back({"EXISTS", k("result:" + rid + ":png")});
  auto replies = c.pipeline(cmds);
  std::lock_guard lock(results_mu_);
  for (std::size_t i = 0; i < rids.size(); ++i) {
    if (replies[i].type != RedisReply::Type::integer || replies[i].integer != 0) continue;
    auto it = std::find_if(results_.begin(), results_.end(), [&](const auto& p) { return p.first == rids[i]; });
    if (it == results_.end()) continue;
    results_bytes_ -= it->second->bytes();
    results_.erase(it);
  }
}

}  // namespace rt::server
