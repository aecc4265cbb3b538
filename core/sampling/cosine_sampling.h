#pragma once
// Cosine-weighted directions about a unit normal (lecture 4): pdf(d) =
// max(0, d.n) / pi, so the diffuse estimator's cos / pdf cancels to pi.

#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

#include "core/sampling/unit_circle.h"

namespace rt {

// Two unit tangents t, b with (t, b, n) right-handed and orthonormal, without
// a branch on n's direction or a division by a small number (Duff et al.,
// "Building an Orthonormal Basis, Revisited", JCGT 2017).
struct Basis {
  glm::vec3 t, b;
};
[[nodiscard]] inline Basis tangent_basis(const glm::vec3& n) {
  const float sign = std::copysign(1.0f, n.z);
  const float a = -1.0f / (sign + n.z);
  const float c = n.x * n.y * a;
  return {glm::vec3(1.0f + sign * n.x * n.x * a, sign * c, -sign * n.x),
          glm::vec3(c, sign + n.y * n.y * a, -n.y)};
}

// u1, u2 uniform in [0, 1): a point of the unit disk by polar mapping
// (radius sqrt(u1)) lifted onto the hemisphere about n (Malley's method).
[[nodiscard]] inline glm::vec3 cosine_direction(const glm::vec3& n, float u1, float u2) {
  const Basis basis = tangent_basis(n);
  const float r = std::sqrt(u1);
  const glm::vec2 phi = unit_circle(u2);
  const float z = std::sqrt(std::fmax(0.0f, 1.0f - u1));
  return glm::normalize(basis.t * (r * phi.x) + basis.b * (r * phi.y) + n * z);
}

[[nodiscard]] inline float cosine_pdf(const glm::vec3& n, const glm::vec3& d) {
  return std::fmax(0.0f, glm::dot(n, d)) * std::numbers::inv_pi_v<float>;
}

}  // namespace rt
