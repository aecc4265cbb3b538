#pragma once

#include <limits>

namespace rt {

// An open-closed range of ray parameters: a hit counts when min < t < max.
struct Interval {
  float min = 0.0f;                                  // exclusive
  float max = std::numeric_limits<float>::infinity();  // exclusive

  [[nodiscard]] constexpr bool surrounds(float t) const { return min < t && t < max; }
};

}  // namespace rt
