#pragma once
// optics::reflect, optics::refract and optics::schlick for four hits at once
// (SSE lanes), with the shadow-ray-style origins spawn_ray() gives the two
// new rays: the same bits in every lane as the scalar functions, because
// each lane does their operations in their order (glm's dot is
// (x x + y y) + z z, normalize is v * (1 / sqrt(dot(v, v))), std::fmax(0, x)
// is maxps(x, 0): 0 for a NaN x) and rt_core has no FMA (-ffp-contract=off).
// A dielectric hit's two square roots, the normalization's square root and
// division and Schlick's division are then one instruction each for four
// hits, instead of a chain of five long-latency scalar instructions per hit.

#include "core/simd/lanes.h"
#include "core/geometry/ray.h"

namespace rt {

struct SpecularLanes {
  lanes::F4 reflected[3];         // optics::reflect(d, n)
  lanes::F4 reflected_origin[3];  // spawn_ray(p, reflected, reflected).origin
  lanes::F4 total_internal;       // all ones where refract() reports total internal reflection
  lanes::F4 refracted[3];         // refract().direction (meaningless where total_internal)
  lanes::F4 refracted_origin[3];  // spawn_ray(p, refracted, refracted).origin
  lanes::F4 k;                    // schlick(refract().cos_theta1, eta1, eta2)
};

// `d`: the rays' unit directions; `n`: the unit shading normals facing them;
// `p`: the hit points; `eta1`, `eta2`: the media the rays leave and enter.
[[nodiscard]] inline SpecularLanes specular_lanes(const lanes::F4 d[3], const lanes::F4 n[3], const lanes::F4 p[3],
                                                  lanes::F4 eta1, lanes::F4 eta2) {
  using lanes::F4;
  SpecularLanes s;
  const F4 eps = F4::splat(kSpawnEpsilon);
  const F4 one = F4::splat(1.0f);
  // reflect: d - (2 dot(n, d)) n
  const F4 dot_nd = (n[0] * d[0] + n[1] * d[1]) + n[2] * d[2];
  const F4 twice = F4::splat(2.0f) * dot_nd;
  for (int a = 0; a < 3; ++a) {
    s.reflected[a] = d[a] - twice * n[a];
    s.reflected_origin[a] = p[a] + eps * s.reflected[a];
  }
  // refract, with eta = eta1 / eta2; -x flips the sign bit, as unary minus does.
  const F4 eta = eta1 / eta2;
  const F4 cos1 = dot_nd ^ F4::splat(-0.0f);
  const F4 sin2 = eta * sqrt(max(one - cos1 * cos1, F4::zero()));
  s.total_internal = gt(sin2, one);
  const F4 cos2 = sqrt(one - sin2 * sin2);
  const F4 c = eta * cos1 - cos2;
  F4 v[3];
  for (int a = 0; a < 3; ++a) v[a] = eta * d[a] + c * n[a];
  const F4 inv_len = one / sqrt((v[0] * v[0] + v[1] * v[1]) + v[2] * v[2]);
  for (int a = 0; a < 3; ++a) {
    s.refracted[a] = v[a] * inv_len;
    s.refracted_origin[a] = p[a] + eps * s.refracted[a];
  }
  // schlick
  const F4 q = (eta1 - eta2) / (eta1 + eta2);
  const F4 r0 = q * q;
  const F4 k = one - cos1;
  s.k = r0 + (one - r0) * ((((k * k) * k) * k) * k);
  return s;
}

// The lanes in arrays, for the scalar code that appends the new rays.
struct SpecularArrays {
  alignas(16) float reflected[3][4];
  alignas(16) float reflected_origin[3][4];
  alignas(16) float refracted[3][4];
  alignas(16) float refracted_origin[3][4];
  alignas(16) float k[4];
  int total_internal = 0;  // bit l: lane l
};

[[nodiscard]] inline SpecularArrays to_arrays(const SpecularLanes& s) {
  SpecularArrays out;
  for (int a = 0; a < 3; ++a) {
    _mm_store_ps(out.reflected[a], s.reflected[a].v);
    _mm_store_ps(out.reflected_origin[a], s.reflected_origin[a].v);
    _mm_store_ps(out.refracted[a], s.refracted[a].v);
    _mm_store_ps(out.refracted_origin[a], s.refracted_origin[a].v);
  }
  _mm_store_ps(out.k, s.k.v);
  out.total_internal = movemask(s.total_internal);
  return out;
}

}  // namespace rt
