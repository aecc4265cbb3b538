#pragma once
// rt-server's settings: each from a command-line flag or its RT_* environment
// variable (flags win), with the defaults below.

#include <chrono>
#include <optional>
#include <string>

#include "api/http/http_api.h"
#include "server/jobs/local_job_service.h"
#include "server/http/log.h"
#include "server/jobs/redis_job_service.h"

namespace rt::server {

struct ServerConfig {
  std::string host = "127.0.0.1";
  int port = 8080;                  // 0 = any free port (printed on stdout)
  int http_threads = 16;            // for ordinary requests; event streams get max_streams more
  int read_timeout_s = 10;          // a client that stalls mid-request is dropped after this
  int write_timeout_s = 30;
  int keep_alive_s = 5;             // idle keep-alive connections are closed after this
  int grace_s = 30;                 // SIGTERM: running jobs may finish within this
  LogFormat log_format = LogFormat::text;
  std::string redis_url;            // empty = the embedded in-process queue
  RedisQueueConfig redis;           // the shared queue's settings (with redis_url)
  LocalQueueConfig queue;
  api::ApiConfig api;
};

// Parses argv and the environment; on a bad value returns nullopt with `error` set.
// `help` is set when --help was asked for.
std::optional<ServerConfig> parse_server_config(int argc, char** argv, std::string& error, bool& help);

[[nodiscard]] std::string server_usage();

}  // namespace rt::server
