#pragma once
// Shared by the fuzz targets: the limits they decode under (the server's
// defaults scaled down so that one input stays well under libFuzzer's 1 s
// timeout, with every check still reachable) and a loud failure for a broken
// property, which libFuzzer records as a crash.

#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "core/limits.h"

namespace rt::fuzz {

inline SceneLimits small_limits() {
  SceneLimits l;
  l.max_width = 256;
  l.max_height = 256;
  l.max_pixels = 64 * 64;
  l.max_ray_depth = 8;  // the JSON default, which the canonical form writes
  l.max_objects = 64;
  l.max_triangles = 256;  // TRIANGLE primitives and mesh triangles: past the objects, still under 1 s
  l.max_lights = 8;
  return l;
}

[[noreturn]] inline void property_failed(const char* what, std::string_view detail = {}) {
  std::fprintf(stderr, "property failed: %s\n", what);
  std::fwrite(detail.data(), 1, detail.size(), stderr);  // may hold NUL bytes
  std::fputc('\n', stderr);
  std::abort();
}

}  // namespace rt::fuzz
