#pragma once
// Reflection, refraction and the Fresnel approximation of lecture 2.

#include <cmath>

#include <glm/geometric.hpp>
#include <glm/vec3.hpp>

namespace rt::optics {

// Mirror `d` about the unit normal `n`.
[[nodiscard]] inline glm::vec3 reflect(const glm::vec3& d, const glm::vec3& n) {
  return d - 2.0f * glm::dot(n, d) * n;
}

// Schlick's approximation: reflectance at cos(theta1) between media eta1 -> eta2.
[[nodiscard]] inline float schlick(float cos_theta1, float eta1, float eta2) {
  const float r0 = ((eta1 - eta2) / (eta1 + eta2)) * ((eta1 - eta2) / (eta1 + eta2));
  const float k = 1.0f - cos_theta1;
  return r0 + (1.0f - r0) * (k * k * k * k * k);
}

struct Refraction {
  bool total_internal = false;  // sin(theta2) > 1: no refracted ray
  float cos_theta1 = 0.0f;
  glm::vec3 direction{0.0f};    // unit refracted direction when !total_internal
};

// Snell's law for unit d arriving at unit n (n facing the ray), eta = eta1 / eta2.
[[nodiscard]] inline Refraction refract(const glm::vec3& d, const glm::vec3& n, float eta) {
  Refraction r;
  r.cos_theta1 = -glm::dot(n, d);
  const float sin_theta2 = eta * std::sqrt(std::fmax(0.0f, 1.0f - r.cos_theta1 * r.cos_theta1));
  if (sin_theta2 > 1.0f) {
    r.total_internal = true;
    return r;
  }
  const float cos_theta2 = std::sqrt(1.0f - sin_theta2 * sin_theta2);
  r.direction = glm::normalize(eta * d + (eta * r.cos_theta1 - cos_theta2) * n);
  return r;
}

}  // namespace rt::optics
