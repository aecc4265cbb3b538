#pragma once
// (cos 2 pi u, sin 2 pi u) for u in [0, 1), the angle of a sampled direction
// about an axis, without libm's sincosf (9 % of a path-traced frame): the
// nearest quarter turn is taken out exactly, and the rest, |x| <= pi/4, goes
// through the Taylor polynomials of degree 7 (sin) and 8 (cos), whose
// truncation errors there are below 3.2e-7 and 2.5e-8. A sampled direction
// is only as exact as its random numbers (2^-24), so that is plenty, and
// every density is computed from the direction actually returned.

#include <numbers>

#include <glm/vec2.hpp>

namespace rt {

[[nodiscard]] inline glm::vec2 unit_circle(float u) {
  const int q = static_cast<int>(4.0f * u + 0.5f);  // the nearest quarter turn, 0..4 (u >= 0)
  const float x = 2.0f * std::numbers::pi_v<float> * (u - 0.25f * static_cast<float>(q));
  const float x2 = x * x;
  const float s = x * (1.0f - x2 * (1.0f / 6.0f - x2 * (1.0f / 120.0f - x2 * (1.0f / 5040.0f))));
  const float c = 1.0f - x2 * (0.5f - x2 * (1.0f / 24.0f - x2 * (1.0f / 720.0f - x2 * (1.0f / 40320.0f))));
  switch (q & 3) {
    case 1: return {-s, c};
    case 2: return {-c, -s};
    case 3: return {s, -c};
    default: return {c, s};
  }
}

}  // namespace rt
