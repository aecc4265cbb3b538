#include "api/http/job_json.h"

#include <ctime>

#include <openssl/evp.h>

#include "api/http/problem.h"
#include "api/codecs/scene_json.h"
#include "core/version.h"

namespace rt::api {

const char* to_string(JobState s) {
  switch (s) {
    case JobState::queued: return "queued";
    case JobState::running: return "running";
    case JobState::succeeded: return "succeeded";
    case JobState::failed: return "failed";
    case JobState::cancelled: return "cancelled";
  }
  return "failed";
}

std::optional<JobState> job_state_from(std::string_view s) {
  for (auto st : {JobState::queued, JobState::running, JobState::succeeded, JobState::failed, JobState::cancelled}) {
    if (s == to_string(st)) return st;
  }
  return std::nullopt;
}

std::string rfc3339(Clock::time_point t) {
  const auto ms = std::chrono::duration_cast<std::chrono::milliseconds>(t.time_since_epoch()).count();
  const std::time_t secs = static_cast<std::time_t>(ms / 1000);
  std::tm tm{};
  gmtime_r(&secs, &tm);
  char buf[40];
  const std::size_t n = std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%S", &tm);
  std::snprintf(buf + n, sizeof buf - n, ".%03dZ", static_cast<int>(ms % 1000));
  return buf;
}

nlohmann::json job_to_json(const JobStatus& s) {
  nlohmann::json j;
  j["id"] = s.id;
  j["state"] = to_string(s.state);
  j["progress"] = s.progress;
  j["width"] = s.width;
  j["height"] = s.height;
  j["created_at"] = rfc3339(s.created_at);
  j["started_at"] = s.started_at ? nlohmann::json(rfc3339(*s.started_at)) : nlohmann::json(nullptr);
  j["finished_at"] = s.finished_at ? nlohmann::json(rfc3339(*s.finished_at)) : nlohmann::json(nullptr);
  j["render_ms"] = s.render_ms ? nlohmann::json(*s.render_ms) : nlohmann::json(nullptr);
  j["rays"] = s.rays;
  j["integrator"] = s.integrator;
  nlohmann::json w = nlohmann::json::array();
  for (const auto& i : s.warnings) w.push_back(issue_to_json(i));
  j["warnings"] = std::move(w);
  if (s.error) {
    j["error"] = {{"type", s.error->type}, {"title", s.error->title}, {"detail", s.error->detail}};
  } else {
    j["error"] = nullptr;
  }
  j["samples"] = s.samples;
  j["samples_done"] = s.samples_done;
  j["pass"] = s.pass;
  j["passes"] = s.passes;
  j["key"] = s.key;
  j["shared"] = s.shared;
  const std::string self = "/v1/jobs/" + s.id;
  j["links"] = {{"self", self},
                {"png", self + "/image.png"},
                {"ppm", self + "/image.ppm"},
                {"pfm", self + "/image.pfm"},
                {"f32", self + "/image.f32"},
                {"events", self + "/events"},
                {"preview", self + "/preview.png"},
                {"compare", self + "/compare"}};
  return j;
}

std::string scene_key(const Scene& scene, const RenderOptions& options) {
  nlohmann::json j;
  j["scene"] = encode_json_scene(scene);
  j["depth_limit_color"] = options.depth_limit_color == DepthLimitColor::black ? "black" : "background";
  j["renderer"] = kRendererVersion;
  // Samples and seed change pixels; named only when not the default, so the
  // keys of 1-sample renders stay what they were.
  if (scene.samples != 1) j["samples"] = scene.samples;
  if (options.seed != 0) j["seed"] = options.seed;
  const std::string canonical = j.dump();
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int len = 0;
  EVP_Digest(canonical.data(), canonical.size(), md, &len, EVP_sha256(), nullptr);
  static constexpr char kHex[] = "0123456789abcdef";
  std::string hex;
  hex.reserve(len * 2);
  for (unsigned int i = 0; i < len; ++i) {
    hex += kHex[md[i] >> 4];
    hex += kHex[md[i] & 15];
  }
  return hex;
}

}  // namespace rt::api
