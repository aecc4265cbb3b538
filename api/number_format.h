#pragma once

#include <charconv>
#include <string>

namespace rt::api {

// Shortest decimal that reads back as the same float.
[[nodiscard]] inline std::string format_float(float v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  return std::string(buf, res.ptr);
}

}  // namespace rt::api
