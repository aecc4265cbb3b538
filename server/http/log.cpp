#include "server/http/log.h"

#include <cstdio>

#include "api/http/job_json.h"
#include "api/http/problem.h"

namespace rt::server {

void Log::write(nlohmann::json record) {
  std::string line;
  const std::string ts = api::rfc3339(api::Clock::now());
  if (format_ == LogFormat::json) {
    record["ts"] = ts;
    line = api::dump_json(record);
  } else {
    line = "ts=" + ts;
    for (const auto& [k, v] : record.items()) {
      line += " " + k + "=";
      if (v.is_string()) {
        const std::string s = v.get<std::string>();
        const bool quote = s.empty() || s.find_first_of(" \"=") != std::string::npos;
        line += quote ? api::dump_json(v) : s;
      } else {
        line += api::dump_json(v);
      }
    }
  }
  line += '\n';
  const std::lock_guard lock(mu_);
  std::fwrite(line.data(), 1, line.size(), stderr);
  std::fflush(stderr);
}

}  // namespace rt::server
