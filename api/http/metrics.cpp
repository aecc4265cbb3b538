#include "api/http/metrics.h"

#include "api/http/metric_text.h"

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
  metric_family(o, "rt_jobs", "gauge", "Jobs by state (records currently held).");
  const std::pair<const char*, std::uint64_t> states[] = {{"queued", q.queued},       {"running", q.running},
                                                          {"succeeded", q.succeeded}, {"failed", q.failed},
                                                          {"cancelled", q.cancelled}};
  for (const auto& [name, v] : states) metric_sample(o, "rt_jobs", v, "state=\"" + std::string(name) + "\"");
  gauge(o, "rt_queue_depth", "Renders waiting for a worker.", q.queue_depth);
  gauge(o, "rt_queue_capacity", "Renders that may wait before submissions get 429.", q.queue_capacity);
  counter(o, "rt_rays_traced_total", "Rays traced (camera, secondary, shadow).", q.rays_total);
  counter(o, "rt_renders_total", "Renders that succeeded.", q.renders_total);
  counter(o, "rt_jobs_shared_total", "Submissions that joined an identical render.", q.shared_total);
  gauge(o, "rt_retained_result_bytes", "Bytes of retained results.", q.retained_bytes);

  metric_family(o, "rt_render_seconds", "histogram", "Wall time of successful renders.");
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
  counter(o, "rt_jobs_accepted_total", "Submissions accepted (202, or 200 for a synchronous render).", accepted_);
  metric_family(o, "rt_jobs_rejected_total", "counter", "Submissions refused, by reason.");
  for (const auto& [reason, v] : rejected_) metric_sample(o, "rt_jobs_rejected_total", v, "reason=\"" + reason + "\"");
  metric_family(o, "rt_http_requests_total", "counter", "HTTP requests by route, method and status code.");
  for (const auto& [k, v] : requests_) {
    const auto& [route, method, status] = k;
    metric_sample(o, "rt_http_requests_total", v,
                  "route=\"" + route + "\",method=\"" + method + "\",code=\"" + std::to_string(status) + "\"");
  }
  return o;
}

}  // namespace rt::api
