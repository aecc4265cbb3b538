#pragma once
// Gradings (API.md, POST /v1/gradings): a set of cases, each a scene and a
// candidate image. Each reference renders as an ordinary job through the
// JobService (so it is deduplicated, queued and, with --redis, rendered by
// any worker); a case is judged (api/grading/grading.h) once its job succeeds.
//
// Gradings advance when they are looked at (a status request or an open
// event stream polls the case jobs): no thread of their own. They live in
// this process, the newest kMaxGradings of them; their case jobs live in
// the JobService like any other.

#include <chrono>
#include <cstdint>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <variant>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/grading/grading.h"
#include "api/http/job_service.h"
#include "api/http/problem.h"
#include "core/scene/limits.h"

namespace rt::api {

class GradingService {
 public:
  static constexpr std::size_t kMaxGradings = 16;
  static constexpr std::size_t kMaxCases = 32;

  GradingService(JobService& jobs, SceneLimits limits, std::int64_t max_image_pixels);
  ~GradingService();
  GradingService(const GradingService&) = delete;
  GradingService& operator=(const GradingService&) = delete;

  // `doc` is the grading JSON (API.md); `parts` are multipart parts by name:
  // "image<N>" (PNG or PPM bytes) and "scene<N>" (any scene encoding) fill
  // case N. The new grading's id, or the problem with the document.
  [[nodiscard]] std::variant<std::string, Problem> create(const nlohmann::json& doc,
                                                          const std::map<std::string, std::string>& parts);

  // The report after advancing the grading; nullopt for an unknown id.
  [[nodiscard]] std::optional<nlohmann::json> report(const std::string& id);
  // A version that grows with every change of the grading (SSE ids).
  [[nodiscard]] std::optional<std::uint64_t> version(const std::string& id);

  enum class Artifact { diff, flip_map, candidate };
  // The case's PNG; nullopt when the grading, case or image does not exist (yet).
  [[nodiscard]] std::optional<std::string> artifact(const std::string& id, std::size_t index, Artifact kind);

 private:
  struct Grading;
  std::shared_ptr<Grading> find(const std::string& id);
  void advance(Grading& g);
  nlohmann::json to_json(const Grading& g) const;

  JobService& jobs_;
  SceneLimits limits_;
  std::int64_t max_pixels_;
  std::mutex mutex_;  // guards gradings_ and order_
  std::map<std::string, std::shared_ptr<Grading>> gradings_;
  std::vector<std::string> order_;  // creation order, for eviction
  std::uint64_t counter_ = 0;
};

}  // namespace rt::api
