#pragma once
// Value checks shared by both scene codecs. Each returns an empty string when
// the value is acceptable, or the reason it is not; the codec adds the place.

#include <cmath>
#include <cstdint>
#include <string>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "core/scene/limits.h"

namespace rt::api::checks {

inline constexpr double kFloatMax = 3.4028234663852886e38;

// A number the float model can hold exactly enough: finite and within float range.
[[nodiscard]] inline std::string finite_float(double v) {
  if (std::isnan(v)) return "is NaN";
  if (std::isinf(v)) return "is infinite";
  if (std::fabs(v) > kFloatMax) return "is out of the range of a 32-bit float";
  return {};
}

[[nodiscard]] inline std::string positive(double v) {
  return v > 0.0 ? std::string{} : "must be greater than 0";
}

[[nodiscard]] inline bool nonzero(const glm::vec3& v) {
  return v.x != 0.0f || v.y != 0.0f || v.z != 0.0f;
}

// A triangle no ray can hit and no normal can be had of (SCENE.md §5): its
// normal (B - A) x (C - A), computed in float as the renderer does, is zero
// or not finite, or its squared length (what normalising divides by) is 0
// or overflows a float.
[[nodiscard]] inline bool zero_area(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c) {
  const glm::vec3 n = glm::cross(b - a, c - a);
  const float len2 = glm::dot(n, n);
  return !(std::isfinite(len2) && len2 > 0.0f);
}

// An integer in [lo, hi] (limit values come from SceneLimits).
[[nodiscard]] inline std::string integer_in(double v, std::int64_t lo, std::int64_t hi) {
  if (v != std::floor(v)) return "must be a whole number";
  if (v < static_cast<double>(lo)) return "must be at least " + std::to_string(lo);
  if (v > static_cast<double>(hi)) return "exceeds the limit of " + std::to_string(hi);
  return {};
}

// Checked as the float the scene stores: a double just below pi (or just
// above 0) rounds to a float at pi (or 0), which the canonical encodings
// would then write and no decoder accept.
[[nodiscard]] inline std::string fov(double v) {
  const auto f = static_cast<float>(v);
  if (!(f > 0.0f && static_cast<double>(f) < 3.14159265358979323846)) {
    return "must be between 0 and pi radians (exclusive)";
  }
  return {};
}

}  // namespace rt::api::checks
