#pragma once
// The rays of one rendered frame, as the Whitted integrator asks them, split
// into the two kinds of query so every tracer answers the same questions.

#include <cstdint>
#include <limits>
#include <vector>

#include "core/geometry/ray.h"

namespace rt::bench {

struct TraceRay {
  Ray ray;
  float t_min = 0.0f;
  float t_max = std::numeric_limits<float>::infinity();  // shadow rays: the distance to a point light
};

struct RaySet {
  std::vector<TraceRay> nearest;  // camera, reflected and refracted rays
  std::vector<TraceRay> shadow;   // shadow rays

  [[nodiscard]] std::uint64_t size() const { return nearest.size() + shadow.size(); }
};

// What a tracer answered: per nearest ray the object index (kMissed for
// none), the primitive of it (a mesh's triangle; 0 for the other shapes) and
// t; per shadow ray whether it is blocked.
inline constexpr std::uint32_t kMissed = 0xffffffffu;

struct TraceAnswers {
  std::vector<std::uint32_t> object;
  std::vector<std::uint32_t> primitive;
  std::vector<float> t;
  std::vector<std::uint8_t> blocked;

  void resize_for(const RaySet& rays) {
    object.assign(rays.nearest.size(), kMissed);
    primitive.assign(rays.nearest.size(), 0);
    t.assign(rays.nearest.size(), 0.0f);
    blocked.assign(rays.shadow.size(), 0);
  }
};

}  // namespace rt::bench
