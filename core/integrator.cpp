#include "core/integrator.h"

#include <array>
#include <cmath>

#include "core/optics.h"

namespace rt {

WhittedIntegrator::WhittedIntegrator(const World& world, const RenderOptions& options)
    : world_(world),
      scene_(world.scene()),
      limit_color_(options.depth_limit_color == DepthLimitColor::black ? glm::vec3(0.0f)
                                                                        : world.scene().background) {}

void WhittedIntegrator::add_light(const Light& light, const Hit& hit, glm::vec3& sum) {
  glm::vec3 l;
  float t_max;
  glm::vec3 intensity = light.intensity;
  if (light.type == LightType::directional) {
    l = light.direction;
    t_max = std::numeric_limits<float>::infinity();
  } else {
    const glm::vec3 to_light = light.position - hit.point;
    const float r = glm::length(to_light);
    l = to_light / r;
    t_max = r;
    const glm::vec3& c = light.attenuation;
    intensity /= c.x + c.y * r + c.z * r * r;
  }
  const float cos_theta = glm::dot(l, hit.normal);
  if (cos_theta <= 0.0f) return;  // behind the surface: no light, no shadow ray needed
  ++rays_;
  if (world_.occluded(spawn_ray(hit.point, hit.normal, l), t_max)) return;
  sum += intensity * cos_theta;
}

glm::vec3 WhittedIntegrator::direct(const Hit& hit) {
  glm::vec3 sum = scene_.ambient;
  for (const Light& light : world_.lights()) add_light(light, hit, sum);
  return sum;
}

glm::vec3 WhittedIntegrator::specular(const Ray& ray, const Hit& hit, const Object& obj, int depth) {
  if (obj.material == Material::metallic) {
    const glm::vec3 r = optics::reflect(ray.direction, hit.normal);
    return obj.color * trace(spawn_ray(hit.point, r, r), depth + 1);
  }
  const float eta1 = hit.inside ? obj.ior : 1.0f;
  const float eta2 = hit.inside ? 1.0f : obj.ior;
  const glm::vec3 r = optics::reflect(ray.direction, hit.normal);
  const optics::Refraction refr = optics::refract(ray.direction, hit.normal, eta1 / eta2);
  const glm::vec3 reflected = trace(spawn_ray(hit.point, r, r), depth + 1);
  if (refr.total_internal) return reflected;
  const float k = optics::schlick(refr.cos_theta1, eta1, eta2);
  glm::vec3 refracted = trace(spawn_ray(hit.point, refr.direction, refr.direction), depth + 1);
  if (!hit.inside) refracted *= obj.color;
  return k * reflected + (1.0f - k) * refracted;
}

glm::vec3 WhittedIntegrator::trace(const Ray& ray, int depth) {
  if (depth > scene_.ray_depth) return limit_color_;
  ++rays_;
  const std::optional<Hit> hit = world_.intersect(ray);
  if (!hit) return scene_.background;
  const Object& obj = scene_.objects[hit->object];
  if (obj.material == Material::diffuse) return obj.color * direct(*hit);
  return specular(ray, *hit, obj, depth);
}

void WhittedIntegrator::li_batch(const Ray* rays, int n, glm::vec3* out) {
  if (scene_.ray_depth < 1) {
    for (int i = 0; i < n; ++i) out[i] = limit_color_;
    return;
  }
  // All camera rays first, then each light's shadow rays of the diffuse
  // hits (every pixel still sums its lights in order), then the recursion of
  // the specular hits, pixel by pixel.
  enum : std::uint8_t { kDone, kDiffuse, kSpecular };
  std::array<Hit, kBatch> hits;
  std::array<glm::vec3, kBatch> sums;
  std::array<std::uint8_t, kBatch> kind{};
  for (int i = 0; i < n; ++i) {
    ++rays_;
    const std::optional<Hit> hit = world_.intersect(rays[i]);
    if (!hit) {
      out[i] = scene_.background;
      kind[i] = kDone;
      continue;
    }
    hits[i] = *hit;
    kind[i] = scene_.objects[hit->object].material == Material::diffuse ? kDiffuse : kSpecular;
    sums[i] = scene_.ambient;
  }
  for (const Light& light : world_.lights()) {
    for (int i = 0; i < n; ++i) {
      if (kind[i] == kDiffuse) add_light(light, hits[i], sums[i]);
    }
  }
  for (int i = 0; i < n; ++i) {
    if (kind[i] == kDone) continue;
    const Object& obj = scene_.objects[hits[i].object];
    out[i] = kind[i] == kDiffuse ? obj.color * sums[i] : specular(rays[i], hits[i], obj, 1);
  }
}

glm::vec3 flat_color(const World& world, const Ray& ray) {
  const std::optional<Hit> hit = world.intersect(ray);
  return hit ? world.scene().objects[hit->object].color : world.scene().background;
}

}  // namespace rt
