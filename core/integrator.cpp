#include "core/integrator.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <optional>
#include <vector>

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

namespace {

// One ray of a batch's path tree. Children come after their parent, so a
// pass from the last node to the first combines every node after its children.
struct PathNode {
  glm::vec3 value{0.0f};      // radiance along the ray, once known
  float k = 0.0f;             // dielectric: Schlick reflectance
  std::uint32_t child = 0;    // the reflected ray's node; the refracted one follows it
  std::uint32_t object = 0;   // the object hit
  std::uint8_t kind = 0;      // PathKind
};

enum PathKind : std::uint8_t {
  kLeaf,         // value is final
  kDiffuse,      // waiting for its level's shadow rays
  kMetal,        // value = color * reflected
  kTotalInner,   // dielectric, total internal reflection: value = reflected
  kGlassInside,  // dielectric from inside: k * reflected + (1 - k) * refracted
  kGlassOutside  // dielectric from outside: the refracted part tinted by the colour
};

// A batch's rays grow level by level up to this many nodes (about 400 KB in
// all); a specular hit that would go past it is finished by the recursive
// trace() on the spot, so memory stays bounded for any depth.
constexpr std::size_t kMaxPathNodes = 4096;

// Per thread and reused by every batch: after the first batches of a thread
// nothing here allocates.
struct Wavefront {
  std::vector<Ray> rays;                  // rays[i] is nodes[i]'s ray
  std::vector<PathNode> nodes;
  std::vector<std::optional<Hit>> hits;   // of the current level
  std::vector<glm::vec3> sums;            // direct light of the current level's diffuse hits
  std::vector<Ray> shadow;                // one light's shadow rays of the current level
  std::vector<float> shadow_t;
  std::vector<std::uint32_t> shadow_of;   // level slot the shadow ray lights
  std::vector<glm::vec3> shadow_term;     // what it adds when unblocked

  Wavefront() {
    rays.reserve(kMaxPathNodes);
    nodes.reserve(kMaxPathNodes);
  }
};

}  // namespace

// Level by level (camera rays, then every reflected and refracted ray of
// those, ...), each level's nearest hits in one intersect_n and each light's
// shadow rays of its diffuse hits in one occluded_n, then the tree is folded
// bottom-up. Every value is computed by the expressions of trace(),
// specular() and add_light(), in their order, so the result is li() bit for bit.
void WhittedIntegrator::li_batch(const Ray* rays, int n, glm::vec3* out) {
  thread_local Wavefront wf;
  wf.rays.assign(rays, rays + n);
  wf.nodes.assign(static_cast<std::size_t>(n), PathNode{});
  const std::vector<Light>& lights = world_.lights();

  for (std::size_t begin = 0, depth = 1; begin < wf.nodes.size(); ++depth) {
    const std::size_t end = wf.nodes.size(), count = end - begin;
    if (depth > static_cast<std::size_t>(scene_.ray_depth)) {
      for (std::size_t i = begin; i < end; ++i) wf.nodes[i] = PathNode{limit_color_};
      break;
    }
    rays_ += count;
    wf.hits.resize(count);
    world_.intersect_n(&wf.rays[begin], static_cast<int>(count), wf.hits.data());
    wf.sums.resize(count);
    bool any_diffuse = false;
    for (std::size_t j = 0; j < count; ++j) {
      PathNode& node = wf.nodes[begin + j];
      const std::optional<Hit>& hit = wf.hits[j];
      if (!hit) {
        node = PathNode{scene_.background};
        continue;
      }
      const Object& obj = scene_.objects[hit->object];
      node.object = hit->object;
      if (obj.material == Material::diffuse) {
        node.kind = kDiffuse;
        wf.sums[j] = scene_.ambient;
        any_diffuse = true;
        continue;
      }
      const Ray ray = wf.rays[begin + j];
      if (wf.nodes.size() + 2 > kMaxPathNodes) {
        node = PathNode{specular(ray, *hit, obj, static_cast<int>(depth))};
        continue;
      }
      // `node` stays valid: nodes never grow past the capacity reserved.
      const glm::vec3 r = optics::reflect(ray.direction, hit->normal);
      node.child = static_cast<std::uint32_t>(wf.nodes.size());
      wf.rays.push_back(spawn_ray(hit->point, r, r));
      wf.nodes.emplace_back();
      if (obj.material == Material::metallic) {
        node.kind = kMetal;
        continue;
      }
      const float eta1 = hit->inside ? obj.ior : 1.0f;
      const float eta2 = hit->inside ? 1.0f : obj.ior;
      const optics::Refraction refr = optics::refract(ray.direction, hit->normal, eta1 / eta2);
      if (refr.total_internal) {
        node.kind = kTotalInner;
        continue;
      }
      node.k = optics::schlick(refr.cos_theta1, eta1, eta2);
      node.kind = hit->inside ? kGlassInside : kGlassOutside;
      wf.rays.push_back(spawn_ray(hit->point, refr.direction, refr.direction));
      wf.nodes.emplace_back();
    }
    if (any_diffuse) {
      for (const Light& light : lights) {
        wf.shadow.clear();
        wf.shadow_t.clear();
        wf.shadow_of.clear();
        wf.shadow_term.clear();
        for (std::size_t j = 0; j < count; ++j) {
          if (wf.nodes[begin + j].kind != kDiffuse) continue;
          const Hit& hit = *wf.hits[j];
          glm::vec3 l;
          float t_max;
          glm::vec3 intensity = light.intensity;
          if (light.type == LightType::directional) {
            l = light.direction;
            t_max = std::numeric_limits<float>::infinity();
          } else {
            const glm::vec3 to_light = light.position - hit.point;
            const float dist = glm::length(to_light);
            l = to_light / dist;
            t_max = dist;
            const glm::vec3& c = light.attenuation;
            intensity /= c.x + c.y * dist + c.z * dist * dist;
          }
          const float cos_theta = glm::dot(l, hit.normal);
          if (cos_theta <= 0.0f) continue;  // behind the surface: no light, no shadow ray needed
          wf.shadow.push_back(spawn_ray(hit.point, hit.normal, l));
          wf.shadow_t.push_back(t_max);
          wf.shadow_of.push_back(static_cast<std::uint32_t>(j));
          wf.shadow_term.push_back(intensity * cos_theta);
        }
        rays_ += wf.shadow.size();
        std::array<bool, kBatch> blocked;
        for (std::size_t s0 = 0; s0 < wf.shadow.size(); s0 += kBatch) {
          const int m = static_cast<int>(std::min<std::size_t>(kBatch, wf.shadow.size() - s0));
          world_.occluded_n(&wf.shadow[s0], &wf.shadow_t[s0], m, blocked.data());
          for (int q = 0; q < m; ++q) {
            if (!blocked[static_cast<std::size_t>(q)]) wf.sums[wf.shadow_of[s0 + q]] += wf.shadow_term[s0 + q];
          }
        }
      }
      for (std::size_t j = 0; j < count; ++j) {
        PathNode& node = wf.nodes[begin + j];
        if (node.kind == kDiffuse) node = PathNode{scene_.objects[node.object].color * wf.sums[j]};
      }
    }
    begin = end;
  }

  for (std::size_t i = wf.nodes.size(); i-- > 0;) {
    PathNode& node = wf.nodes[i];
    if (node.kind == kLeaf) continue;
    const Object& obj = scene_.objects[node.object];
    const glm::vec3 reflected = wf.nodes[node.child].value;
    switch (node.kind) {
      case kMetal: node.value = obj.color * reflected; break;
      case kTotalInner: node.value = reflected; break;
      default: {
        glm::vec3 refracted = wf.nodes[node.child + 1].value;
        if (node.kind == kGlassOutside) refracted *= obj.color;
        node.value = node.k * reflected + (1.0f - node.k) * refracted;
      }
    }
  }
  for (int i = 0; i < n; ++i) out[i] = wf.nodes[static_cast<std::size_t>(i)].value;
}

glm::vec3 flat_color(const World& world, const Ray& ray) {
  const std::optional<Hit> hit = world.intersect(ray);
  return hit ? world.scene().objects[hit->object].color : world.scene().background;
}

}  // namespace rt
