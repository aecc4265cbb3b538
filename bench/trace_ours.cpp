#include "bench/trace_ours.h"

#include <algorithm>
#include <array>
#include <optional>

namespace rt::bench {

// The rays go to World's batch queries 64 at a time, as the integrator asks
// them (copied out of the recorded set inside the timed part, as the Embree
// tracers fill their ray structures). Nearest rays go through trace_n: t,
// object and primitive, what rtcIntersect answers; building the shading
// Hit from them (World::complete_hit) is the renderer's work, timed in its
// rows, not here.
void trace_ours(const World& world, const RaySet& rays, TraceAnswers& out) {
  constexpr std::size_t kChunk = 64;
  std::array<Ray, kChunk> batch;
  std::array<float, kChunk> t_max;
  std::array<HitRecord, kChunk> hits;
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
      world.trace_n(batch.data(), static_cast<int>(n), hits.data());
      for (std::size_t k = 0; k < n; ++k) {
        const HitRecord& h = hits[k];
        out.object[i + k] = h.hit() ? h.object : kMissed;
        out.primitive[i + k] = h.hit() ? h.primitive : 0;
        out.t[i + k] = h.hit() ? h.t : 0.0f;
      }
      continue;
    }
    // The recorder's nearest rays all have the default range; a ray set
    // that does not goes through the single-ray query with its range.
    for (std::size_t k = 0; k < n; ++k) {
      const TraceRay& r = rays.nearest[i + k];
      const std::optional<Hit> h = world.intersect(r.ray, Interval{r.t_min, r.t_max});
      out.object[i + k] = h ? h->object : kMissed;
      out.primitive[i + k] = h ? h->primitive : 0;
      out.t[i + k] = h ? h->t : 0.0f;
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
