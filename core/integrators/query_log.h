#pragma once
// What an integrator asks the World, for tools that replay its queries
// (bench/ray_recorder records a frame's rays through this instead of
// copying the integrator's control flow). Called once per batch query, not
// per ray; the renderer passes no log, so a render pays one null check a
// batch.

#include "core/geometry/ray.h"

namespace rt {

class QueryLog {
 public:
  virtual ~QueryLog() = default;
  // n nearest-hit queries over (0, inf) of rays at path depth `depth` (the
  // camera ray is 1).
  virtual void nearest(const Ray* rays, int n, int depth) = 0;
  // n shadow queries over (0, t_max[i]) towards light `light` (index into
  // Scene::lights).
  virtual void shadow(const Ray* rays, const float* t_max, int n, int light) = 0;
};

}  // namespace rt
