#pragma once
// The Prometheus text exposition format, one family at a time: its HELP and
// TYPE lines, then samples. Shared by the API's metrics (api/http/metrics.cpp) and
// the HTTP server's connection figures (server/http/http_server.cpp), which
// the /metrics route concatenates, so both write the format the same way.

#include <cstdint>
#include <string>
#include <string_view>

namespace rt::api {

// "# HELP name help\n# TYPE name type\n"; type is gauge, counter or histogram.
inline void metric_family(std::string& o, std::string_view name, std::string_view type, std::string_view help) {
  o.append("# HELP ").append(name).append(" ").append(help).append("\n");
  o.append("# TYPE ").append(name).append(" ").append(type).append("\n");
}

// "name{labels} value\n"; labels are written as given (`state="queued"`), none when empty.
inline void metric_sample(std::string& o, std::string_view name, std::uint64_t value, std::string_view labels = {}) {
  o.append(name);
  if (!labels.empty()) o.append("{").append(labels).append("}");
  o.append(" ").append(std::to_string(value)).append("\n");
}

// A family of one unlabelled sample.
inline void gauge(std::string& o, std::string_view name, std::string_view help, std::uint64_t value) {
  metric_family(o, name, "gauge", help);
  metric_sample(o, name, value);
}
inline void counter(std::string& o, std::string_view name, std::string_view help, std::uint64_t value) {
  metric_family(o, name, "counter", help);
  metric_sample(o, name, value);
}

}  // namespace rt::api
