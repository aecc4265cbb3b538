#pragma once
// Prometheus text exposition, written by hand: HTTP requests by route, method
// and code here; job and render figures from the JobService.

#include <cstdint>
#include <map>
#include <mutex>
#include <string>
#include <tuple>

#include "api/http/job_service.h"

namespace rt::api {

class HttpMetrics {
 public:
  void count(const std::string& route, const std::string& method, int status);
  void count_rejected(const std::string& reason);  // submissions refused (queue_full, shutting_down, invalid, ...)
  void count_accepted();
  [[nodiscard]] std::string exposition(const QueueStats& q) const;

 private:
  mutable std::mutex mu_;  // per request, never per ray
  std::map<std::tuple<std::string, std::string, int>, std::uint64_t> requests_;
  std::map<std::string, std::uint64_t> rejected_;
  std::uint64_t accepted_ = 0;
};

}  // namespace rt::api
