#include "bench/trace_ours.h"

#include <algorithm>
#include <array>
#include <optional>

namespace rt::bench {

// The rays go to World's batch queries 64 at a time, as the integrator asks
// them (copied out of the recorded set inside the timed part, as the Embree
// tracers fill their ray structures).
void trace_ours(const World& world, const RaySet& rays, TraceAnswers& out) {
  constexpr std::size_t kChunk = 64;
  std::array<Ray, kChunk> batch;
  std::array<float, kChunk> t_max;
  std::array<std::optional<Hit>, kChunk> hits;
  std::array<bool, kChunk> blocked;
  for (std::size_t i = 0; i < rays.nearest.size(); i += kChunk) {
    const std::size_t n = std::min(kChunk, rays.nearest.size() - i);
    bool default_range = true;
    for (std::size_t k = 0; k < n; ++k) {
      const TraceRay& r = rays.nearest[i + k];
      batch[k] = r.ray;
      default_range = default_range && r.t_min == Interval{}.min && r.t_max == Interval{}.max;
    }
    if (default_range) {
      world.intersect_n(batch.data(), static_cast<int>(n), hits.data());
    } else {
      for (std::size_t k = 0; k < n; ++k) {
        const TraceRay& r = rays.nearest[i + k];
        hits[k] = world.intersect(r.ray, Interval{r.t_min, r.t_max});
      }
    }
    for (std::size_t k = 0; k < n; ++k) {
      out.object[i + k] = hits[k] ? hits[k]->object : kMissed;
      out.primitive[i + k] = hits[k] ? hits[k]->primitive : 0;
      out.t[i + k] = hits[k] ? hits[k]->t : 0.0f;
    }
  }
  for (std::size_t i = 0; i < rays.shadow.size(); i += kChunk) {
    const std::size_t n = std::min(kChunk, rays.shadow.size() - i);
    for (std::size_t k = 0; k < n; ++k) {
      batch[k] = rays.shadow[i + k].ray;
      t_max[k] = rays.shadow[i + k].t_max;
    }
    world.occluded_n(batch.data(), t_max.data(), static_cast<int>(n), blocked.data());
    for (std::size_t k = 0; k < n; ++k) out.blocked[i + k] = blocked[k] ? 1 : 0;
  }
}

}  // namespace rt::bench
