#include "core/lights/light_set.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <utility>

#include <glm/geometric.hpp>

#include "core/integrators/integrator_traits.h"
#include "core/sampling/unit_circle.h"

namespace rt {

namespace {

// A sphere about the analytic objects' and meshes' placements that holds
// their extents (planes, unbounded, aside): the receiver of a directional
// light's or the background's flux. Object sizes bound boxes and
// ellipsoids; a mesh is bounded by its transformed vertices' reach.
float bounding_radius(const Scene& scene) {
  glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
  auto grow = [&](const glm::vec3& c, float r) {
    lo = glm::min(lo, c - r);
    hi = glm::max(hi, c + r);
  };
  for (const Object& o : scene.objects) {
    switch (o.shape) {
      case ShapeType::plane: break;
      case ShapeType::triangle:
        for (const glm::vec3& v : o.vertices) grow(o.position, glm::length(v));
        break;
      case ShapeType::mesh: {
        if (o.mesh >= scene.meshes.size() || scene.meshes[o.mesh] == nullptr) break;
        float reach = 0.0f;
        for (const glm::vec3& p : scene.meshes[o.mesh]->positions) reach = std::max(reach, glm::length(o.linear * p));
        grow(o.position, reach);
        break;
      }
      default: grow(o.position, glm::length(o.size));
    }
  }
  if (!(lo.x <= hi.x)) return 0.0f;
  return 0.5f * glm::length(hi - lo);
}

}  // namespace

LightSet::LightSet(const Scene& scene, std::vector<Light> punctual)
    : punctual_(std::move(punctual)),
      area_(scene),
      background_color_(scene.background),
      // The background lights a scene whose emitters are its lights (the path integrator).
      background_(traits(scene.integrator).emission && scene.background != glm::vec3(0.0f)),
      scene_radius_(bounding_radius(scene)) {}

LightKind LightSet::kind(std::size_t i) const {
  if (i < punctual_.size()) {
    return punctual_[i].type == LightType::directional ? LightKind::directional : LightKind::point;
  }
  return i - punctual_.size() < area_.size() ? LightKind::area : LightKind::background;
}

LightLiSample LightSet::sample_li(std::size_t i, const glm::vec3& x, const glm::vec3& u) const {
  LightLiSample s;
  switch (kind(i)) {
    case LightKind::directional:
    case LightKind::point: {
      // sample_light's operations in its order (lecture 2), without the
      // surface: the cosine is the caller's.
      const Light& light = punctual_[i];
      s.delta = true;
      s.pdf = 1.0f;
      s.li = light.intensity;
      if (light.type == LightType::directional) {
        s.wi = light.direction;
        s.distance = std::numeric_limits<float>::infinity();
      } else {
        const glm::vec3 to_light = light.position - x;
        const float r = glm::length(to_light);
        s.wi = to_light / r;
        s.distance = r;
        const glm::vec3& c = light.attenuation;
        s.li /= c.x + c.y * r + c.z * r * r;
      }
      return s;
    }
    case LightKind::area: {
      const std::size_t e = i - punctual_.size();
      const float uu[3] = {u.x, u.y, u.z};
      const glm::vec3 to = area_.point_on(e, uu) - x;
      s.distance = glm::length(to);
      if (!(s.distance > 0.0f)) return s;  // on the light itself: nothing to sample
      s.wi = to / s.distance;
      s.pdf = area_.pdf_of(e, x, s.wi);
      s.li = area_.emission(e);
      return s;
    }
    case LightKind::background: {
      // Uniform over the sphere: the background is the same from every direction.
      const float z = 1.0f - 2.0f * u.x;
      const float r = std::sqrt(std::fmax(0.0f, 1.0f - z * z));
      const glm::vec2 phi = unit_circle(u.y);
      s.wi = glm::vec3(r * phi.x, r * phi.y, z);
      s.pdf = 0.25f * std::numbers::inv_pi_v<float>;
      s.li = background_color_;
      s.distance = std::numeric_limits<float>::infinity();
      return s;
    }
  }
  return s;
}

float LightSet::pdf_li(std::size_t i, const glm::vec3& x, const glm::vec3& wi) const {
  switch (kind(i)) {
    case LightKind::directional:
    case LightKind::point: return 0.0f;
    case LightKind::area: return area_.pdf_of(i - punctual_.size(), x, wi);
    case LightKind::background: return 0.25f * std::numbers::inv_pi_v<float>;
  }
  return 0.0f;
}

glm::vec3 LightSet::power(std::size_t i) const {
  constexpr float pi = std::numbers::pi_v<float>;
  const float disc = pi * scene_radius_ * scene_radius_;
  switch (kind(i)) {
    case LightKind::directional: return disc * punctual_[i].intensity;
    case LightKind::point: return 4.0f * pi * punctual_[i].intensity;
    case LightKind::area: {
      const std::size_t e = i - punctual_.size();
      return (area_.two_sided(e) ? 2.0f : 1.0f) * pi * area_.area(e) * area_.emission(e);
    }
    case LightKind::background: return disc * pi * background_color_;
  }
  return glm::vec3(0.0f);
}

}  // namespace rt
