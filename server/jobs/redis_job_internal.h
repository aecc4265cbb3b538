#pragma once
// What the files of RedisJobService share; private to server/jobs/. The class
// is one JobService split by role: redis_job_service.cpp (the job store:
// construction, scripts, reading, submitting, stopping), redis_tile_queue.cpp
// (how a render is cut into tiles), redis_tile_worker.cpp (workers rendering
// tiles off the stream), redis_assembler.cpp (the owner turning tiles into a
// result) and redis_recovery.cpp (leases, take-over, a Redis that restarted).

#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdlib>
#include <ctime>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/render/renderer.h"
#include "core/accel/world.h"
#include "server/jobs/redis_job_service.h"

namespace rt::server {

namespace redis_internal {

using api::JobState;
using Steady = std::chrono::steady_clock;
using Args = std::vector<std::string>;

inline constexpr const char* kGroup = "workers";
inline constexpr int kMaxTiles = 4096;                     // per render: bounds the submit script and the stream
inline constexpr int kGoneTtlS = 86400;                    // a trimmed job id answers 410 this long
inline constexpr std::chrono::milliseconds kPoll{20};      // how often the assembler looks at its renders
inline constexpr std::chrono::milliseconds kStatusPoll{50};  // wait_for_change's polling of the job hash
inline constexpr std::size_t kMaxContexts = 8;             // renders a process keeps a World of
inline constexpr std::size_t kResultCacheBytes = std::size_t{256} << 20;
inline constexpr double kDefaultNsPerUnit = 20.0;          // cost_units() -> ns on a 2020s x86 core, until measured


inline std::int64_t now_ms() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(api::Clock::now().time_since_epoch()).count();
}

inline api::Clock::time_point from_ms(long long ms) {
  return api::Clock::time_point(std::chrono::duration_cast<api::Clock::duration>(std::chrono::milliseconds(ms)));
}

inline std::optional<long long> to_int(const RedisReply& r) { return r.as_int(); }

inline std::string warnings_json(const std::vector<api::SceneIssue>& w) {
  nlohmann::json a = nlohmann::json::array();
  for (const auto& i : w) a.push_back({i.line, i.pointer, i.message});
  return a.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

inline std::vector<api::SceneIssue> warnings_from(const std::string& s) {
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

inline double thread_cpu_ns() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e9 + static_cast<double>(ts.tv_nsec);
}

inline bool is_noscript(const RedisReply& r) { return r.type == RedisReply::Type::error && r.str.rfind("NOSCRIPT", 0) == 0; }

inline std::string hostname() {
  char buf[256] = {};
  if (gethostname(buf, sizeof buf - 1) != 0) return "host";
  return buf;
}

// The render hash's `dlc` field carries the render options that change
// pixels: the depth-limit colour, then " seed=S" and " samples=N" when they
// are not the defaults (a field written before samples existed reads as
// seed 0, the scene's samples).
inline std::string options_field(const RenderOptions& o, int samples) {
  std::string f = o.depth_limit_color == DepthLimitColor::black ? "black" : "background";
  if (o.seed != 0) f += " seed=" + std::to_string(o.seed);
  if (samples != 1) f += " samples=" + std::to_string(samples);
  return f;
}

struct OptionsField {
  RenderOptions options;
  std::optional<int> samples;
};

inline OptionsField parse_options_field(const std::string& f) {
  OptionsField out;
  std::size_t pos = 0;
  for (bool first = true; pos <= f.size(); first = false) {
    std::size_t end = f.find(' ', pos);
    if (end == std::string::npos) end = f.size();
    const std::string word = f.substr(pos, end - pos);
    if (first) {
      out.options.depth_limit_color = word == "black" ? DepthLimitColor::black : DepthLimitColor::background;
    } else if (word.rfind("seed=", 0) == 0) {
      out.options.seed = std::strtoull(word.c_str() + 5, nullptr, 10);
    } else if (word.rfind("samples=", 0) == 0) {
      const long v = std::strtol(word.c_str() + 8, nullptr, 10);
      if (v >= 1 && v <= (1 << 24)) out.samples = static_cast<int>(v);
    }
    pos = end + 1;
  }
  return out;
}

// Permissive limits for decoding a scene a server already accepted under its own limits.
inline api::DecodeOptions trusted_decode() {
  api::DecodeOptions o;
  o.limits.max_width = o.limits.max_height = 1 << 20;
  o.limits.max_pixels = std::int64_t{1} << 40;
  o.limits.max_ray_depth = 1 << 20;
  o.limits.max_samples = 2147483647;  // Scene::samples is an int
  o.limits.max_objects = o.limits.max_lights = std::int64_t{1} << 40;
  o.limits.max_triangles = std::int64_t{1} << 40;
  return o;
}

}  // namespace redis_internal

struct RedisJobService::RenderContext {
  std::string rid;
  Scene scene;
  std::unique_ptr<World> world;  // refers to `scene`: the context never moves (held by shared_ptr)
  RenderOptions options;
  TileGeometry geo;
  double units = 1.0;  // cost_units(scene)
};

}  // namespace rt::server
