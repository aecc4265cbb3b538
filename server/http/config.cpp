#include "server/http/config.h"

#include <charconv>
#include <cstdlib>
#include <functional>
#include <string_view>
#include <vector>

namespace rt::server {

namespace {

struct Option {
  std::string_view flag;   // --name
  std::string_view env;    // RT_NAME
  std::string_view help;
  std::function<bool(const std::string&)> set;  // false on a bad value
};

template <typename T>
std::function<bool(const std::string&)> integer(T& dst, long long lo, long long hi) {
  return [&dst, lo, hi](const std::string& v) {
    long long x = 0;
    const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), x);
    if (ec != std::errc() || p != v.data() + v.size() || x < lo || x > hi) return false;
    dst = static_cast<T>(x);
    return true;
  };
}

std::function<bool(const std::string&)> text(std::string& dst) {
  return [&dst](const std::string& v) {
    dst = v;
    return true;
  };
}

std::function<bool(const std::string&)> millis(std::chrono::milliseconds& dst, long long lo, long long hi) {
  return [&dst, lo, hi](const std::string& v) {
    long long x = 0;
    const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), x);
    if (ec != std::errc() || p != v.data() + v.size() || x < lo || x > hi) return false;
    dst = std::chrono::milliseconds(x);
    return true;
  };
}

std::vector<Option> options(ServerConfig& c, LogFormat& fmt_out, bool& fmt_set) {
  constexpr long long kBig = 1LL << 50;
  return {
      {"--host", "RT_HOST", "address to bind (default 127.0.0.1)", text(c.host)},
      {"--port", "RT_PORT", "port (default 8080; 0 = any free port)", integer(c.port, 0, 65535)},
      {"--token", "RT_TOKEN", "API bearer token for /v1/ (default none: open)", text(c.api.token)},
      {"--render-workers", "RT_RENDER_WORKERS", "renders in parallel (default 1)", integer(c.queue.workers, 1, 256)},
      {"--render-threads", "RT_RENDER_THREADS", "threads per render (default 0 = all cores)", integer(c.queue.render_threads, 0, 1024)},
      {"--http-threads", "RT_HTTP_THREADS", "HTTP worker threads for ordinary requests (default 16); --max-streams more are started for event streams", integer(c.http_threads, 1, 1024)},
      {"--max-streams", "RT_MAX_STREAMS", "concurrent event streams (default 8)", integer(c.api.max_streams, 0, 1024)},
      {"--queue-capacity", "RT_QUEUE_CAPACITY", "renders waiting before 429 (default 64)", integer(c.queue.queue_capacity, 0, 1000000)},
      {"--max-body-bytes", "RT_MAX_BODY_BYTES", "request body limit (default 64 MiB: a 200k-TRIANGLE course scene is about 30 MB)", integer(c.api.max_body_bytes, 1, kBig)},
      {"--max-pixels", "RT_MAX_PIXELS", "width x height limit (default 16777216)", integer(c.api.limits.max_pixels, 1, kBig)},
      {"--max-width", "RT_MAX_WIDTH", "width limit (default 16384)", integer(c.api.limits.max_width, 1, 1 << 20)},
      {"--max-height", "RT_MAX_HEIGHT", "height limit (default 16384)", integer(c.api.limits.max_height, 1, 1 << 20)},
      {"--max-ray-depth", "RT_MAX_RAY_DEPTH", "RAY_DEPTH limit (default 64)", integer(c.api.limits.max_ray_depth, 1, 1024)},
      {"--max-objects", "RT_MAX_OBJECTS", "objects per scene, triangles aside (default 100000)", integer(c.api.limits.max_objects, 0, kBig)},
      {"--max-triangles", "RT_MAX_TRIANGLES", "triangles per scene: TRIANGLE primitives and mesh triangles, once per placement (default 4000000)", integer(c.api.limits.max_triangles, 0, kBig)},
      {"--max-samples", "RT_MAX_SAMPLES", "samples per pixel (default 65536)", integer(c.api.limits.max_samples, 1, 2147483647)},
      {"--max-lights", "RT_MAX_LIGHTS", "lights per scene (default 1024)", integer(c.api.limits.max_lights, 0, kBig)},
      {"--max-samples", "RT_MAX_SAMPLES", "samples per pixel, SAMPLES or ?samples= (default 65536)", integer(c.api.limits.max_samples, 1, 1 << 24)},
      {"--max-compare-pixels", "RT_MAX_COMPARE_PIXELS", "reference image pixel limit (default 16777216)", integer(c.api.max_compare_pixels, 1, kBig)},
      {"--retain-results", "RT_RETAIN_RESULTS", "results kept (default 64)", integer(c.queue.max_results, 0, kBig)},
      {"--retain-bytes", "RT_RETAIN_BYTES", "result bytes kept (default 1 GiB)", integer(c.queue.max_result_bytes, 0, kBig)},
      {"--retain-seconds", "RT_RETAIN_SECONDS", "result age kept (default 3600)",
       [&c](const std::string& v) {
         long long x = 0;
         const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), x);
         if (ec != std::errc() || p != v.data() + v.size() || x < 0) return false;
         c.queue.max_result_age = std::chrono::seconds(x);
         return true;
       }},
      {"--max-render-seconds", "RT_MAX_RENDER_SECONDS", "a render running longer fails (default 600; 0 = no limit)",
       [&c](const std::string& v) {
         long long x = 0;
         const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), x);
         if (ec != std::errc() || p != v.data() + v.size() || x < 0) return false;
         c.queue.max_render_time = std::chrono::seconds(x);
         return true;
       }},
      {"--max-jobs", "RT_MAX_JOBS", "job records kept (default 10000)", integer(c.queue.max_jobs, 1, kBig)},
      {"--fault-injection", "RT_FAULT_INJECTION", "1 = test only: scenes with BG_COLOR -911 K 0 fail in the render worker (default 0)",
       integer(c.queue.fault_injection, 0, 1)},
      {"--hold-renders-while", "RT_HOLD_RENDERS_WHILE", "test only: while this file exists, renders wait once they have done the share of their work it names (empty: before starting); cancel and the time limit still stop them",
       text(c.queue.hold_renders_while)},
      {"--grace-seconds", "RT_GRACE_SECONDS", "SIGTERM grace period for running jobs (default 30)", integer(c.grace_s, 0, 86400)},
      {"--read-timeout", "RT_READ_TIMEOUT", "seconds a client may stall mid-request (default 10)", integer(c.read_timeout_s, 1, 3600)},
      {"--keep-alive", "RT_KEEP_ALIVE", "idle keep-alive seconds (default 5)", integer(c.keep_alive_s, 1, 3600)},
      {"--sync-timeout-ms", "RT_SYNC_TIMEOUT_MS", "POST /v1/render default wait (default 30000)", millis(c.api.sync_timeout, 0, 3600000)},
      {"--heartbeat-ms", "RT_HEARTBEAT_MS", "event stream heartbeat (default 10000)", millis(c.api.heartbeat, 100, 3600000)},
      {"--web-dir", "RT_WEB_DIR", "frontend files (default: the source tree's server/web)", text(c.api.web_dir)},
      {"--examples-dir", "RT_EXAMPLES_DIR", "example scenes (default: the source tree's server/examples)", text(c.api.examples_dir)},
      {"--redis", "RT_REDIS", "redis://host:port: use the shared Redis queue instead of the in-process one", text(c.redis_url)},
      {"--redis-prefix", "RT_REDIS_PREFIX", "with --redis: key prefix (default rt:)", text(c.redis.prefix)},
      {"--worker-only", "RT_WORKER_ONLY", "with --redis: render tiles only, no HTTP (a switch; or =true/false)",
       [&c](const std::string& v) {
         if (v == "true" || v == "1") c.redis.worker_only = true;
         else if (v == "false" || v == "0") c.redis.worker_only = false;
         else return false;
         return true;
       }},
      {"--tile-workers", "RT_TILE_WORKERS", "with --redis: tile-rendering threads (default --render-threads or all cores; 0 = none)",
       integer(c.redis.tile_workers, 0, 1024)},
      {"--tile-ms", "RT_TILE_MS", "with --redis: target time of one tile on one thread (default 50)", millis(c.redis.tile_target, 1, 60000)},
      {"--claim-idle-ms", "RT_CLAIM_IDLE_MS", "with --redis: reclaim a tile pending this long (default 5000)", millis(c.redis.claim_idle, 10, 3600000)},
      {"--max-deliveries", "RT_MAX_DELIVERIES", "with --redis: deliveries of a tile before it fails its job (default 3)", integer(c.redis.max_deliveries, 1, 1000)},
      {"--lease-ms", "RT_LEASE_MS", "with --redis: assembly lease; another server takes over after it lapses (default 3000)", millis(c.redis.lease, 100, 3600000)},
      {"--log-format", "RT_LOG_FORMAT", "text or json (default text)",
       [&fmt_out, &fmt_set](const std::string& v) {
         if (v == "text") fmt_out = LogFormat::text;
         else if (v == "json") fmt_out = LogFormat::json;
         else return false;
         fmt_set = true;
         return true;
       }},
  };
}

}  // namespace

std::string server_usage() {
  ServerConfig c;
  LogFormat f{};
  bool s = false;
  std::string out = "usage: rt-server [options]\n";
  for (const auto& o : options(c, f, s)) {
    const bool is_switch = o.flag == "--worker-only";
    out += "  " + std::string(o.flag) + (is_switch ? "      " : " VALUE");
    out.append(o.flag.size() < 22 ? 22 - o.flag.size() : 1, ' ');
    out += std::string(o.help) + "  [" + std::string(o.env) + "]\n";
  }
  return out;
}

std::optional<ServerConfig> parse_server_config(int argc, char** argv, std::string& error, bool& help) {
  ServerConfig c;
#ifdef RT_SOURCE_DIR
  c.api.web_dir = std::string(RT_SOURCE_DIR) + "/server/web";
  c.api.examples_dir = std::string(RT_SOURCE_DIR) + "/server/examples";
#endif
  LogFormat fmt = LogFormat::text;
  bool fmt_set = false;
  const auto opts = options(c, fmt, fmt_set);
  for (const auto& o : opts) {
    if (const char* v = std::getenv(std::string(o.env).c_str()); v != nullptr) {
      if (!o.set(v)) {
        error = "bad value for " + std::string(o.env) + ": '" + v + "'";
        return std::nullopt;
      }
    }
  }
  for (int i = 1; i < argc; ++i) {
    std::string a = argv[i];
    if (a == "-h" || a == "--help") {
      help = true;
      return std::nullopt;
    }
    if (a == "--worker-only") {  // a switch: no value
      c.redis.worker_only = true;
      continue;
    }
    std::string value;
    bool has_value = false;
    if (auto eq = a.find('='); eq != std::string::npos) {
      value = a.substr(eq + 1);
      a.resize(eq);
      has_value = true;
    }
    const Option* opt = nullptr;
    for (const auto& o : opts) {
      if (o.flag == a) opt = &o;
    }
    if (opt == nullptr) {
      error = "unknown option '" + a + "'";
      return std::nullopt;
    }
    if (!has_value) {
      if (i + 1 >= argc) {
        error = a + " needs a value";
        return std::nullopt;
      }
      value = argv[++i];
    }
    if (!opt->set(value)) {
      error = "bad value for " + a + ": '" + value + "'";
      return std::nullopt;
    }
  }
  c.log_format = fmt;
  if (c.redis.worker_only && c.redis_url.empty()) {
    error = "--worker-only needs --redis (workers take their tiles from the shared queue)";
    return std::nullopt;
  }
  if (c.redis.worker_only && c.redis.tile_workers == 0) {
    error = "--worker-only with --tile-workers 0 would do nothing";
    return std::nullopt;
  }
  return c;
}

}  // namespace rt::server
