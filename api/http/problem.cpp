#include "api/http/problem.h"

#include <httplib.h>

namespace rt::api {

namespace {

struct KindInfo {
  int status;
  const char* slug;
  const char* title;
};

KindInfo info(ErrorKind k) {
  switch (k) {
    case ErrorKind::bad_request: return {400, "bad-request", "Bad request"};
    case ErrorKind::invalid_scene: return {400, "invalid-scene", "The scene is not valid"};
    case ErrorKind::unauthorized: return {401, "unauthorized", "Missing or wrong bearer token"};
    case ErrorKind::not_found: return {404, "not-found", "Not found"};
    case ErrorKind::method_not_allowed: return {405, "method-not-allowed", "Method not allowed"};
    case ErrorKind::conflict: return {409, "not-ready", "The job has not succeeded"};
    case ErrorKind::gone: return {410, "gone", "The job's result is gone"};
    case ErrorKind::payload_too_large: return {413, "too-large", "Over a configured limit"};
    case ErrorKind::unsupported_media_type: return {415, "unsupported-media-type", "Unsupported Content-Type"};
    case ErrorKind::unprocessable: return {422, "unprocessable", "The request cannot be processed"};
    case ErrorKind::too_many_requests: return {429, "queue-full", "The render queue is full"};
    case ErrorKind::internal: return {500, "internal", "Internal error"};
    case ErrorKind::unavailable: return {503, "unavailable", "Service unavailable"};
  }
  return {500, "internal", "Internal error"};
}

}  // namespace

int status_of(ErrorKind kind) { return info(kind).status; }

nlohmann::json Problem::to_json() const {
  const KindInfo i = info(kind);
  nlohmann::json j = extra.is_object() ? extra : nlohmann::json::object();
  j["type"] = std::string("/problems/") + i.slug;
  j["title"] = i.title;
  j["status"] = i.status;
  j["detail"] = detail;
  return j;
}

nlohmann::json issue_to_json(const SceneIssue& issue) {
  nlohmann::json j;
  if (issue.line > 0) j["line"] = issue.line;
  else if (!issue.scene_wide) j["path"] = issue.pointer;  // a scene-wide text issue has no place
  j["message"] = issue.message;
  return j;
}

Problem scene_problem(const SceneDecode& decoded) {
  Problem p{decoded.over_limit ? ErrorKind::payload_too_large : ErrorKind::invalid_scene, {}, {}};
  nlohmann::json errors = nlohmann::json::array();
  for (const auto& e : decoded.errors) errors.push_back(issue_to_json(e));
  p.detail = decoded.errors.empty() ? "invalid scene" : describe(decoded.errors.front());
  if (decoded.errors.size() > 1) p.detail += " (and " + std::to_string(decoded.errors.size() - 1) + " more)";
  p.extra["errors"] = std::move(errors);
  if (!decoded.warnings.empty()) {
    nlohmann::json w = nlohmann::json::array();
    for (const auto& e : decoded.warnings) w.push_back(issue_to_json(e));
    p.extra["warnings"] = std::move(w);
  }
  return p;
}

std::string dump_json(const nlohmann::json& j) {
  return j.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

void write_problem(httplib::Response& res, const Problem& problem) {
  res.status = status_of(problem.kind);
  res.set_content(dump_json(problem.to_json()), "application/problem+json");
}

}  // namespace rt::api
