// RedisJobService, the tile queue: how a render is cut into tiles on the stream, sized by measured cost.
// (The class is split by role across server/jobs/redis_*.cpp: see redis_job_internal.h.)
#include "server/jobs/redis_job_service.h"

#include <algorithm>
#include <cmath>

#include "core/integrators/integrator_traits.h"
#include "server/jobs/redis_job_internal.h"

namespace rt::server {

using namespace redis_internal;

double RedisJobService::cost_units(const Scene& s) {
  // The shape of a pixel's cost: each level of depth a path may reach costs
  // a nearest-hit query and a shadow query per light, each growing with the
  // log of the object count (BVH depth); dielectrics split paths in two, so
  // their share of the objects makes depth count more. The nanoseconds per
  // unit are measured by the workers (calib_ns_); this only has to rank
  // scenes to within a factor of 2 or so (docs/SCALE_OUT.md).
  const double objects = static_cast<double>(s.objects.size());
  const double bvh = 1.0 + std::log2(1.0 + objects) / 4.0;
  if (!traits(s.integrator).ray_depth) return bvh;  // one nearest hit a sample
  const double depth = std::clamp(s.ray_depth, 1, 16);
  const double lights = static_cast<double>(std::max<std::size_t>(1, s.lights.size()));
  const auto dielectrics = std::count_if(s.objects.begin(), s.objects.end(),
                                         [](const Object& o) { return o.material == Material::dielectric; });
  const double split = objects > 0 ? static_cast<double>(dielectrics) / objects : 0.0;
  return depth * (1.0 + split * depth / 2.0) * (1.0 + 0.5 * lights) * bvh;
}

RedisJobService::TileGeometry RedisJobService::tiling(const Scene& s) const {
  const double calibrated = calib_ns_.load();
  const double ns = (calibrated > 0.0 ? calibrated : kDefaultNsPerUnit) * cost_units(s);
  const double target_ns = static_cast<double>(config_.tile_target.count()) * 1e6;
  const std::int64_t pixels = static_cast<std::int64_t>(s.width) * s.height;
  std::int64_t per_tile = std::max<std::int64_t>(256, static_cast<std::int64_t>(target_ns / ns));
  per_tile = std::max<std::int64_t>(per_tile, (pixels + kMaxTiles - 1) / kMaxTiles);
  TileGeometry g;
  g.width = s.width;
  g.height = s.height;
  // Bands of whole rows when a row is cheap enough (contiguous copies), else pieces of a row.
  g.tile_w = static_cast<int>(std::min<std::int64_t>(s.width, per_tile));
  g.tile_h = static_cast<int>(std::clamp<std::int64_t>(per_tile / g.tile_w, 1, s.height));
  g.cols = (s.width + g.tile_w - 1) / g.tile_w;
  g.rows = (s.height + g.tile_h - 1) / g.tile_h;
  return g;
}

}  // namespace rt::server
