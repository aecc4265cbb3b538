#include "core/world.h"

#include <glm/gtc/quaternion.hpp>

#include "core/shapes.h"

namespace rt {

World::World(const Scene& scene) : scene_(scene) {
  prepared_.reserve(scene.objects.size());
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const Object& o = scene.objects[i];
    Prepared p;
    p.to_world = glm::mat3_cast(glm::normalize(o.rotation));
    p.to_local = glm::transpose(p.to_world);
    p.position = o.position;
    p.shape = o.shape;
    p.index = static_cast<std::uint32_t>(i);
    switch (o.shape) {
      case ShapeType::plane: p.size = glm::normalize(p.to_world * o.size); break;
      case ShapeType::ellipsoid: p.size = 1.0f / o.size; break;
      case ShapeType::box: p.size = o.size; break;
    }
    prepared_.push_back(p);
  }
  lights_ = scene.lights;
  for (Light& l : lights_) l.direction = glm::normalize(l.direction);
}

float World::hit_t(const Prepared& p, const Ray& ray, Interval range) {
  const glm::vec3 o_w = ray.origin - p.position;
  switch (p.shape) {
    case ShapeType::plane:
      // Planes are tested in world space: the normal was rotated once at build time.
      return shapes::intersect_plane(p.size, o_w, ray.direction, range);
    case ShapeType::ellipsoid:
      return shapes::intersect_ellipsoid(p.size, p.to_local * o_w, p.to_local * ray.direction,
                                         range);
    case ShapeType::box:
      return shapes::intersect_box(p.size, p.to_local * o_w, 1.0f / (p.to_local * ray.direction),
                                   range);
  }
  return shapes::kMiss;
}

Hit World::make_hit(const Prepared& p, const Ray& ray, float t) const {
  Hit h;
  h.t = t;
  h.point = ray_at(ray, t);
  h.object = p.index;
  glm::vec3 n;
  switch (p.shape) {
    case ShapeType::plane: n = p.size; break;
    case ShapeType::ellipsoid: {
      const glm::vec3 local = p.to_local * (h.point - p.position);
      n = glm::normalize(p.to_world * shapes::ellipsoid_normal(local, p.size));
      break;
    }
    case ShapeType::box: {
      const glm::vec3 local = p.to_local * (h.point - p.position);
      n = p.to_world * shapes::box_normal(local, p.size);
      break;
    }
  }
  if (glm::dot(ray.direction, n) > 0.0f) {
    n = -n;
    h.inside = true;
  }
  h.normal = n;
  return h;
}

std::optional<Hit> World::intersect(const Ray& ray, Interval range) const {
  const Prepared* best = nullptr;
  for (const Prepared& p : prepared_) {
    const float t = hit_t(p, ray, range);
    if (t < range.max) {
      range.max = t;
      best = &p;
    }
  }
  if (best == nullptr) return std::nullopt;
  return make_hit(*best, ray, range.max);
}

bool World::occluded(const Ray& ray, float t_max) const {
  const Interval range{0.0f, t_max};
  for (const Prepared& p : prepared_) {
    if (hit_t(p, ray, range) < t_max) return true;
  }
  return false;
}

}  // namespace rt
