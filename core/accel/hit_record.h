#pragma once
// What a nearest-hit query finds before the shading Hit is built, as every
// part of a World (core/accel/world.h) reports it.

#include <cstdint>

namespace rt {

// The ray's t and which object and primitive, as Embree's rtcIntersect
// returns them (World::trace_n), plus what World::complete_hit needs to
// build the Hit (normal, point, barycentrics) from it. 20 bytes.
struct HitRecord {
  static constexpr std::uint32_t kNone = 0xffffffffu;  // `object` when nothing was hit
  float t = __builtin_inff();        // +inf when nothing was hit
  std::uint32_t object = kNone;      // index into Scene::objects
  std::uint32_t primitive = 0;       // as Hit::primitive
  // The World's triangle instance hit (>= 0), or -1: an analytic object (or nothing).
  std::int32_t instance = -1;
  // The instance's triangle (its mesh index), or the analytic object's
  // record in the World (an internal code, meaningful only to complete_hit).
  std::uint32_t record = 0;

  [[nodiscard]] bool hit() const { return object != kNone; }
};

}  // namespace rt
