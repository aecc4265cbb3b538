#pragma once
// Structured log lines on stderr: one record per request and per job
// transition, as JSON objects or as key=value text.

#include <mutex>
#include <string>

#include <nlohmann/json.hpp>

namespace rt::server {

enum class LogFormat { text, json };

class Log {
 public:
  explicit Log(LogFormat format) : format_(format) {}
  void write(nlohmann::json record);

 private:
  LogFormat format_;
  std::mutex mu_;  // one line at a time; never on a per-ray path
};

}  // namespace rt::server
