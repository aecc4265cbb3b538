#pragma once
// The HTTP face of the service (API.md): registers every route of kRoutes on
// a cpp-httplib server over a JobService. Handlers never throw: every failure
// becomes a problem+json answer through write_problem().

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include <nlohmann/json.hpp>

#include "api/http/job_service.h"
#include "api/http/metrics.h"
#include "core/scene/limits.h"

namespace httplib {
class Server;
}

namespace rt::api {

struct ApiConfig {
  std::string token;                              // bearer token for /v1/; empty = open
  SceneLimits limits;                             // scene sizes and counts
  // Request bodies (scenes, reference images): a 200k-TRIANGLE course scene is ~30 MB.
  std::size_t max_body_bytes = 64u << 20;
  std::int64_t max_compare_pixels = 4096LL * 4096;  // reference image pixels
  int max_streams = 8;                            // concurrent event streams
  std::chrono::milliseconds heartbeat{10000};     // SSE comment interval
  std::chrono::milliseconds sync_timeout{30000};  // POST /v1/render default wait
  std::chrono::milliseconds max_sync_timeout{300000};
  std::string web_dir;                            // static frontend files; empty = none
  std::string examples_dir;                       // example scenes for the frontend; empty = none
  std::function<void(const nlohmann::json&)> log; // one record per request
  std::function<std::string()> extra_metrics;     // appended to /metrics (the HTTP server's connection figures)
};

// cpp-httplib 0.11 limits only bodies with a Content-Length; the connection
// layer (server/http_server.cpp) cuts a chunked one past max_body_bytes and
// says so here, on the request's thread, so that the answer is 413 rather
// than the 400 of an unreadable request.
void set_body_over_limit(bool over);

class HttpApi {
 public:
  HttpApi(httplib::Server& server, JobService& jobs, ApiConfig config);
  ~HttpApi();
  HttpApi(const HttpApi&) = delete;
  HttpApi& operator=(const HttpApi&) = delete;

  [[nodiscard]] HttpMetrics& metrics();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rt::api
