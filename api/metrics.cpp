#include "api/metrics.h"

#include <cstdio>
#include <iterator>

namespace rt::api {

void HttpMetrics::count(const std::string& route, const std::string& method, int status) {
  std::lock_guard lock(mu_);
  ++requests_[{route, method, status}];
}

void HttpMetrics::count_rejected(const std::string& reason) {
  std::lock_guard lock(mu_);
  ++rejected_[reason];
}

void HttpMetrics::count_accepted() {
  std::lock_guard lock(mu_);
  ++accepted_;
}

namespace {
std::string num(double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.9g", v);
  return buf;
}
}  // namespace

std::string HttpMetrics::exposition(const QueueStats& q) const {
  std::string o;
  o += "# HELP rt_jobs Jobs by state (records currently held).\n# TYPE rt_jobs gauge\n";
  const std::pair<const char*, std::uint64_t> states[] = {{"queued", q.queued},       {"running", q.running},
                                                          {"succeeded", q.succeeded}, {"failed", q.failed},
                                                          {"cancelled", q.cancelled}};
  for (const auto& [name, v] : states) o += "rt_jobs{state=\"" + std::string(name) + "\"} " + std::to_string(v) + "\n";
  o += "# HELP rt_queue_depth Renders waiting for a worker.\n# TYPE rt_queue_depth gauge\n";
  o += "rt_queue_depth " + std::to_string(q.queue_depth) + "\n";
  o += "# HELP rt_queue_capacity Renders that may wait before submissions get 429.\n# TYPE rt_queue_capacity gauge\n";
  o += "rt_queue_capacity " + std::to_string(q.queue_capacity) + "\n";
  o += "# HELP rt_rays_traced_total Rays traced (camera, secondary, shadow).\n# TYPE rt_rays_traced_total counter\n";
  o += "rt_rays_traced_total " + std::to_string(q.rays_total) + "\n";
  o += "# HELP rt_renders_total Renders that succeeded.\n# TYPE rt_renders_total counter\n";
  o += "rt_renders_total " + std::to_string(q.renders_total) + "\n";
  o += "# HELP rt_jobs_shared_total Submissions that joined an identical render.\n# TYPE rt_jobs_shared_total counter\n";
  o += "rt_jobs_shared_total " + std::to_string(q.shared_total) + "\n";
  o += "# HELP rt_retained_result_bytes Bytes of retained results.\n# TYPE rt_retained_result_bytes gauge\n";
  o += "rt_retained_result_bytes " + std::to_string(q.retained_bytes) + "\n";

  o += "# HELP rt_render_seconds Wall time of successful renders.\n# TYPE rt_render_seconds histogram\n";
  std::uint64_t cumulative = 0;
  for (std::size_t i = 0; i < std::size(kRenderSecondsBuckets); ++i) {
    cumulative += i < q.render_seconds_counts.size() ? q.render_seconds_counts[i] : 0;
    o += "rt_render_seconds_bucket{le=\"" + num(kRenderSecondsBuckets[i]) + "\"} " + std::to_string(cumulative) + "\n";
  }
  if (!q.render_seconds_counts.empty()) cumulative += q.render_seconds_counts.back();
  o += "rt_render_seconds_bucket{le=\"+Inf\"} " + std::to_string(cumulative) + "\n";
  o += "rt_render_seconds_sum " + num(q.render_seconds_sum) + "\n";
  o += "rt_render_seconds_count " + std::to_string(cumulative) + "\n";

  std::lock_guard lock(mu_);
  o += "# HELP rt_jobs_accepted_total Submissions accepted (202, or 200 for a synchronous render).\n"
       "# TYPE rt_jobs_accepted_total counter\n";
  o += "rt_jobs_accepted_total " + std::to_string(accepted_) + "\n";
  o += "# HELP rt_jobs_rejected_total Submissions refused, by reason.\n# TYPE rt_jobs_rejected_total counter\n";
  for (const auto& [reason, v] : rejected_) {
    o += "rt_jobs_rejected_total{reason=\"" + reason + "\"} " + std::to_string(v) + "\n";
  }
  o += "# HELP rt_http_requests_total HTTP requests by route, method and status code.\n"
       "# TYPE rt_http_requests_total counter\n";
  for (const auto& [k, v] : requests_) {
    const auto& [route, method, status] = k;
    o += "rt_http_requests_total{route=\"" + route + "\",method=\"" + method + "\",code=\"" + std::to_string(status) +
         "\"} " + std::to_string(v) + "\n";
  }
  return o;
}

}  // namespace rt::api
