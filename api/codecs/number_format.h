#pragma once

#include <charconv>
#include <cmath>
#include <string>

namespace rt::api {

// Shortest decimal that reads back as the same float. The one exception is
// the largest float, 3.4028234663852886e38: its shortest form 3.4028235e38
// is, as a double, past it, and the decoders (which read doubles and refuse
// what is beyond float range) would refuse it; it is written with the 17
// digits of its exact double value instead.
[[nodiscard]] inline std::string format_float(float v) {
  char buf[40];
  auto res = std::to_chars(buf, buf + sizeof buf, v);
  double d = 0.0;
  std::from_chars(buf, res.ptr, d);
  if (std::fabs(d) > 3.4028234663852886e38) {
    res = std::to_chars(buf, buf + sizeof buf, static_cast<double>(v), std::chars_format::general, 17);
  }
  return std::string(buf, res.ptr);
}

}  // namespace rt::api
