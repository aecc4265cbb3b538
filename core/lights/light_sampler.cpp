#include "core/lights/light_sampler.h"

#include "core/sampling/unit_circle.h"

#include <algorithm>
#include <cmath>
#include <numbers>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

namespace rt {

void LightSampler::add_triangle(const glm::vec3& a, const glm::vec3& b, const glm::vec3& c,
                                const glm::vec3& emission) {
  const glm::vec3 n = glm::cross(b - a, c - a);
  const float twice_area = glm::length(n);
  if (!(twice_area > 0.0f) || !std::isfinite(twice_area)) return;  // never hit, never sampled
  Emitter e;
  e.shape = ShapeType::triangle;
  e.position = a;  // to_local stays I: pdf_one gets world coordinates relative to a
  e.size = b - a;
  e.inv_size = c - a;
  e.inv_size2 = n / twice_area;  // unit normal
  e.inv_measure = 2.0f / twice_area;
  e.area = 0.5f * twice_area;
  e.emission = emission;
  lights_.push_back(e);
}

LightSampler::LightSampler(const Scene& scene) {
  std::size_t mesh_triangles = 0;
  for (const Object& o : scene.objects) {
    if (o.emission == glm::vec3(0.0f)) continue;
    if (o.shape == ShapeType::triangle) {
      const glm::mat3 r = glm::mat3_cast(glm::normalize(o.rotation));
      add_triangle(o.position + r * o.vertices[0], o.position + r * o.vertices[1], o.position + r * o.vertices[2],
                   o.emission);
      continue;
    }
    if (o.shape == ShapeType::mesh) {
      // Each triangle is one light of the uniform choice, and pdf() visits
      // every light: an emitting mesh past kMaxMeshLights triangles in all
      // is left to the paths' own bounces (BSDF sampling; still unbiased).
      if (o.mesh >= scene.meshes.size() || scene.meshes[o.mesh] == nullptr) continue;
      const Mesh& m = *scene.meshes[o.mesh];
      mesh_triangles += m.triangle_count();
      if (mesh_triangles > kMaxMeshLights) continue;
      const glm::mat3 l = glm::mat3_cast(glm::normalize(o.rotation)) * o.linear;
      for (std::size_t i = 0; i + 2 < m.indices.size(); i += 3) {
        if (m.indices[i] >= m.positions.size() || m.indices[i + 1] >= m.positions.size() ||
            m.indices[i + 2] >= m.positions.size()) {
          continue;
        }
        add_triangle(o.position + l * m.positions[m.indices[i]], o.position + l * m.positions[m.indices[i + 1]],
                     o.position + l * m.positions[m.indices[i + 2]], o.emission);
      }
      continue;
    }
    if (o.shape == ShapeType::plane) continue;
    Emitter e;
    e.to_world = glm::mat3_cast(glm::normalize(o.rotation));
    e.to_local = glm::transpose(e.to_world);
    e.position = o.position;
    e.size = o.size;
    e.inv_size = 1.0f / o.size;
    e.inv_size2 = e.inv_size * e.inv_size;
    e.shape = o.shape;
    e.emission = o.emission;
    const glm::vec3& s = o.size;
    if (o.shape == ShapeType::box) {
      // Each pair of faces normal to axis k has area 2 * (2 s_i)(2 s_j).
      const float ax = s.y * s.z, ay = s.x * s.z, az = s.x * s.y, sum = ax + ay + az;
      e.face_cdf[0] = ax / sum;
      e.face_cdf[1] = (ax + ay) / sum;
      e.inv_measure = 1.0f / (8.0f * sum);
      e.area = 8.0f * sum;
    } else {
      e.inv_measure = 1.0f / (4.0f * std::numbers::pi_v<float> * s.x * s.y * s.z);
      // Thomsen: 4 pi ((a^p b^p + a^p c^p + b^p c^p) / 3)^(1/p), p = 1.6075.
      constexpr float p = 1.6075f;
      const float ap = std::pow(std::fabs(s.x), p), bp = std::pow(std::fabs(s.y), p), cp = std::pow(std::fabs(s.z), p);
      e.area = 4.0f * std::numbers::pi_v<float> * std::pow((ap * bp + ap * cp + bp * cp) / 3.0f, 1.0f / p);
    }
    lights_.push_back(e);
  }
  if (!lights_.empty()) inv_count_ = 1.0f / static_cast<float>(lights_.size());
}

// Inlined into sample(), the path integrator's per-bounce call.
[[gnu::always_inline]] inline glm::vec3 LightSampler::point_of(const Emitter& e, const float u[3]) {
  glm::vec3 p;
  if (e.shape == ShapeType::triangle) {
    // Uniform by area: a = 1 - sqrt(u1), b = sqrt(u1) (1 - u2), c = sqrt(u1) u2.
    const float s = std::sqrt(u[1]);
    return e.position + (s * (1.0f - u[2])) * e.size + (s * u[2]) * e.inv_size;
  }
  if (e.shape == ShapeType::box) {
    // The face pair by area, then its side from what is left of u[0].
    const int k = u[0] < e.face_cdf[0] ? 0 : u[0] < e.face_cdf[1] ? 1 : 2;
    const float lo = k == 0 ? 0.0f : e.face_cdf[k - 1];
    const float hi = k == 2 ? 1.0f : e.face_cdf[k];
    const float side = (u[0] - lo) < 0.5f * (hi - lo) ? -1.0f : 1.0f;
    const int a = (k + 1) % 3, b = (k + 2) % 3;
    p[k] = side * e.size[k];
    p[a] = (2.0f * u[1] - 1.0f) * e.size[a];
    p[b] = (2.0f * u[2] - 1.0f) * e.size[b];
  } else {
    const float z = 1.0f - 2.0f * u[1];
    const float r = std::sqrt(std::fmax(0.0f, 1.0f - z * z));
    const glm::vec2 phi = unit_circle(u[2]);
    p = e.size * glm::vec3(r * phi.x, r * phi.y, z);
  }
  return e.position + e.to_world * p;
}

glm::vec3 LightSampler::sample(const glm::vec3& x, const float u[4]) const {
  const std::size_t count = lights_.size();
  const auto i = std::min(static_cast<std::size_t>(u[0] * static_cast<float>(count)), count - 1);
  return glm::normalize(point_of(lights_[i], u + 1) - x);
}

glm::vec3 LightSampler::point_on(std::size_t i, const float u[3]) const { return point_of(lights_[i], u); }

float LightSampler::pdf_of(std::size_t i, const glm::vec3& x, const glm::vec3& d) const {
  const Emitter& e = lights_[i];
  return pdf_one(e, e.to_local * (x - e.position), e.to_local * d);
}

// In object space (a rotation keeps lengths and angles). A box point's
// density is 1 / area; an ellipsoid point F(n) = r n of the unit sphere has
// density 1 / (4 pi sqrt(nx^2 ry^2 rz^2 + rx^2 ny^2 rz^2 + rx^2 ry^2 nz^2))
// (lecture 4) = 1 / (4 pi rx ry rz |g|) with g = p / r^2 its (unnormalised)
// normal, so p_area t^2 / |cos| = t^2 / (4 pi rx ry rz |d.g|): no square root.
//
// The ellipsoid's crossings come from the ray's closest approach to the
// centre, not from the discriminant b^2 - ac: from a point far from a light
// (the floor near the horizon) that difference of two large numbers
// cancels to noise in float, and a direction aimed at the light got
// density 0 here while its ray still hit the light, which weighed it 2x
// (measured: practice3_2's distant floor 25x too bright). What rounding
// still leaves at a silhouette, core/integrators/path_integrator.cpp handles.
float LightSampler::pdf_one(const Emitter& e, const glm::vec3& o, const glm::vec3& d) {
  float sum = 0.0f;
  if (e.shape == ShapeType::triangle) {
    // o is relative to vertex a; Moller-Trumbore against edges e1, e2.
    const glm::vec3& e1 = e.size;
    const glm::vec3& e2 = e.inv_size;
    const glm::vec3 p = glm::cross(d, e2);
    const float det = glm::dot(e1, p);
    if (det == 0.0f || !std::isfinite(det)) return 0.0f;
    const float inv = 1.0f / det;
    const glm::vec3 s = o;
    const float b1 = glm::dot(s, p) * inv;
    if (!(b1 >= 0.0f && b1 <= 1.0f)) return 0.0f;
    const glm::vec3 q = glm::cross(s, e1);
    const float b2 = glm::dot(d, q) * inv;
    if (!(b2 >= 0.0f && b1 + b2 <= 1.0f)) return 0.0f;
    const float t = glm::dot(e2, q) * inv;
    const float cos_g = std::fabs(glm::dot(d, e.inv_size2));
    if (!(t > 0.0f) || !(cos_g > 0.0f)) return 0.0f;
    return t * t / cos_g * e.inv_measure;
  }
  if (e.shape == ShapeType::ellipsoid) {
    const glm::vec3 os = o * e.inv_size, ds = d * e.inv_size;
    const float inv_a = 1.0f / glm::dot(ds, ds);
    const float t0 = -glm::dot(os, ds) * inv_a;  // the closest approach (in scaled space)
    const glm::vec3 q = os + t0 * ds;
    const float h = 1.0f - glm::dot(q, q);  // disc / a^2
    if (!(h > 0.0f)) return 0.0f;
    const float s = std::sqrt(h * inv_a);
    for (const float t : {t0 - s, t0 + s}) {
      if (!(t > 0.0f)) continue;
      const float cos_g = std::fabs(glm::dot(d, (o + t * d) * e.inv_size2));
      if (cos_g > 0.0f) sum += t * t / cos_g;
    }
    return sum * e.inv_measure;
  }
  const glm::vec3 inv_d = 1.0f / d;
  const glm::vec3 t1 = (-e.size - o) * inv_d, t2 = (e.size - o) * inv_d;
  const glm::vec3 lo = glm::min(t1, t2), hi = glm::max(t1, t2);
  // The axis of each crossing is the face it crosses: |cos| = |d_k|.
  int k_near = 0, k_far = 0;
  for (int k = 1; k < 3; ++k) {
    if (lo[k] > lo[k_near]) k_near = k;
    if (hi[k] < hi[k_far]) k_far = k;
  }
  if (!(lo[k_near] <= hi[k_far])) return 0.0f;  // also a NaN slab (d_k = 0 on a face plane)
  if (lo[k_near] > 0.0f) sum += lo[k_near] * lo[k_near] / std::fabs(d[k_near]);
  if (hi[k_far] > 0.0f) sum += hi[k_far] * hi[k_far] / std::fabs(d[k_far]);
  return sum * e.inv_measure;
}

float LightSampler::pdf(const glm::vec3& x, const glm::vec3& d) const {
  float sum = 0.0f;
  for (const Emitter& e : lights_) sum += pdf_one(e, e.to_local * (x - e.position), e.to_local * d);
  return sum * inv_count_;
}

}  // namespace rt
