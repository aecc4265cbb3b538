#pragma once
// sample_light() for four hits at once (SSE lanes), the same bits in every
// lane: each lane does the scalar function's operations in its order (glm's
// length is sqrt((x x + y y) + z z), its dot the same sum, a vec3 divided by
// a scalar divides each component), and rt_core has no FMA
// (-ffp-contract=off). A point light's square root and six divisions are
// then one sqrtps and six divps for four hits instead of seven scalar
// instructions per hit.

#include <limits>

#include "core/simd/lanes.h"
#include "core/lights/light_sample.h"

namespace rt {

struct LightSampleLanes {
  lanes::F4 l[3];       // unit direction towards the light
  lanes::F4 t_max;      // the shadow ray's length (+inf for a directional light)
  lanes::F4 cos_theta;  // dot(l, normal)
  lanes::F4 term[3];    // intensity (attenuated for a point light) * cos_theta
};

// `p`, `n`: the hits' points and unit normals, one hit a lane.
[[nodiscard]] inline LightSampleLanes sample_light_lanes(const Light& light, const lanes::F4 p[3],
                                                         const lanes::F4 n[3]) {
  using lanes::F4;
  LightSampleLanes s;
  F4 intensity[3] = {F4::splat(light.intensity.x), F4::splat(light.intensity.y), F4::splat(light.intensity.z)};
  if (light.type == LightType::directional) {
    for (int a = 0; a < 3; ++a) s.l[a] = F4::splat(light.direction[a]);
    s.t_max = F4::splat(std::numeric_limits<float>::infinity());
  } else {
    F4 to_light[3];
    for (int a = 0; a < 3; ++a) to_light[a] = F4::splat(light.position[a]) - p[a];
    const F4 r = sqrt((to_light[0] * to_light[0] + to_light[1] * to_light[1]) + to_light[2] * to_light[2]);
    for (int a = 0; a < 3; ++a) s.l[a] = to_light[a] / r;
    s.t_max = r;
    const glm::vec3& c = light.attenuation;
    const F4 attenuation = (F4::splat(c.x) + F4::splat(c.y) * r) + F4::splat(c.z) * r * r;
    for (int a = 0; a < 3; ++a) intensity[a] = intensity[a] / attenuation;
  }
  s.cos_theta = (s.l[0] * n[0] + s.l[1] * n[1]) + s.l[2] * n[2];
  for (int a = 0; a < 3; ++a) s.term[a] = intensity[a] * s.cos_theta;
  return s;
}

}  // namespace rt
