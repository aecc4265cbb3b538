#pragma once
// Rays copied into one array per coordinate, for the RayArrays forms of
// World's queries.

#include <vector>

#include "core/geometry/ray.h"
#include "core/accel/ray_arrays.h"

namespace rt::test {

struct RayColumns {
  explicit RayColumns(const std::vector<Ray>& rays) {
    for (const Ray& r : rays) {
      for (int a = 0; a < 3; ++a) {
        origin[a].push_back(r.origin[a]);
        direction[a].push_back(r.direction[a]);
      }
    }
  }
  [[nodiscard]] RayArrays arrays() const {
    RayArrays r;
    for (int a = 0; a < 3; ++a) {
      r.origin[a] = origin[a].data();
      r.direction[a] = direction[a].data();
    }
    return r;
  }
  std::vector<float> origin[3], direction[3];
};

}  // namespace rt::test
