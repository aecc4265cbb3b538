#include "bench/trace_ours.h"

namespace rt::bench {

void trace_ours(const World& world, const RaySet& rays, TraceAnswers& out) {
  for (std::size_t i = 0; i < rays.nearest.size(); ++i) {
    const TraceRay& r = rays.nearest[i];
    const std::optional<Hit> hit = world.intersect(r.ray, Interval{r.t_min, r.t_max});
    out.object[i] = hit ? hit->object : kMissed;
    out.t[i] = hit ? hit->t : 0.0f;
  }
  for (std::size_t i = 0; i < rays.shadow.size(); ++i) {
    out.blocked[i] = world.occluded(rays.shadow[i].ray, rays.shadow[i].t_max) ? 1 : 0;
  }
}

}  // namespace rt::bench
