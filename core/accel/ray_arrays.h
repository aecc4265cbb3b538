#pragma once
// n rays as arrays, one per coordinate (structure of arrays): what a packet
// test loads lane by lane, with no transpose of 24-byte Rays. The integrator
// writes its shadow rays this way, from the lanes that computed them.

#include "core/geometry/ray.h"

namespace rt {

struct RayArrays {
  const float* origin[3] = {nullptr, nullptr, nullptr};     // origin x, y, z of ray i at [i]
  const float* direction[3] = {nullptr, nullptr, nullptr};  // unit direction likewise

  // The arrays from ray `first` on.
  [[nodiscard]] RayArrays from(int first) const {
    RayArrays r;
    for (int a = 0; a < 3; ++a) {
      r.origin[a] = origin[a] + first;
      r.direction[a] = direction[a] + first;
    }
    return r;
  }
  // Rays [0, n) as Rays, into out[0, n) (for code that takes Rays).
  void copy_to(int n, Ray* out) const {
    for (int i = 0; i < n; ++i) {
      for (int a = 0; a < 3; ++a) {
        out[i].origin[a] = origin[a][i];
        out[i].direction[a] = direction[a][i];
      }
    }
  }
};

}  // namespace rt
