#pragma once
// Every error the API answers, as RFC 9457 problem details: one function maps
// an error kind to its status code, type and title.

#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/codecs/scene_decode.h"

namespace httplib {
struct Response;
}

namespace rt::api {

enum class ErrorKind {
  bad_request,             // 400: malformed query or body
  invalid_scene,           // 400: the scene does not decode
  unauthorized,            // 401
  not_found,               // 404
  method_not_allowed,      // 405
  conflict,                // 409: image of a job that has not succeeded
  gone,                    // 410: evicted or deleted
  payload_too_large,       // 413: body or scene over a configured limit
  unsupported_media_type,  // 415
  unprocessable,           // 422: e.g. reference image of the wrong size
  too_many_requests,       // 429: queue full
  internal,                // 500
  unavailable,             // 503: draining, stream cap, sync render timeout
};

[[nodiscard]] int status_of(ErrorKind kind);

struct Problem {
  ErrorKind kind = ErrorKind::internal;
  std::string detail;
  nlohmann::json extra = nlohmann::json::object();  // members beside type/title/status/detail

  [[nodiscard]] nlohmann::json to_json() const;
};

[[nodiscard]] Problem scene_problem(const SceneDecode& decoded);

// Writes the problem as the response: status, problem+json body.
void write_problem(httplib::Response& res, const Problem& problem);

// JSON that never throws on bad UTF-8 in echoed input (replaced by U+FFFD).
[[nodiscard]] std::string dump_json(const nlohmann::json& j);

[[nodiscard]] nlohmann::json issue_to_json(const SceneIssue& issue);

}  // namespace rt::api
