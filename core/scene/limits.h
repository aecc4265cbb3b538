#pragma once
// Bounds on the numbers in a scene that size memory or time. The codecs check
// them before anything is allocated; the server makes them configurable.

#include <cstdint>

namespace rt {

struct SceneLimits {
  std::int64_t max_width = 16384;          // pixels
  std::int64_t max_height = 16384;         // pixels
  std::int64_t max_pixels = 4096LL * 4096; // width x height; 16.7 M pixels = 200 MB of float RGB
  std::int64_t max_ray_depth = 64;         // rays on a path
  std::int64_t max_objects = 100000;   // analytic shapes and mesh objects
  // Triangles in all (SCENE.md §5): every TRIANGLE primitive and every
  // triangle of every mesh object (a mesh placed twice counts twice: the
  // render time grows with it). Triangle primitives count here, not in
  // max_objects, so a 200k-triangle course scene loads by default.
  std::int64_t max_triangles = 4000000;
  std::int64_t max_lights = 1024;
  // Samples per pixel (SCENE.md §7): render time grows with it, so it is
  // bounded like the pixels; 64k is 16x the course references' ~4k.
  std::int64_t max_samples = 65536;
};

}  // namespace rt
