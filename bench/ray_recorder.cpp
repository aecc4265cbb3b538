#include "bench/ray_recorder.h"

#include <algorithm>

#include "core/camera_rays.h"
#include "core/light_sample.h"
#include "core/optics.h"

namespace rt::bench {
namespace {

// A copy of WhittedIntegrator's control flow (the shading itself is dropped:
// only which rays get asked matters). Kept in step with core/whitted_integrator.cpp;
// rt-bench checks the count against RenderStats::rays.
class Recorder {
 public:
  Recorder(const World& world, RaySet& out) : world_(world), scene_(world.scene()), out_(out) {}

  void trace(const Ray& ray, int depth) {
    if (depth > scene_.ray_depth) return;
    out_.nearest.push_back(TraceRay{ray, 0.0f, std::numeric_limits<float>::infinity()});
    nearest_key_.push_back(depth);
    const std::optional<Hit> hit = world_.intersect(ray);
    if (!hit) return;
    const Object& obj = scene_.objects[hit->object];
    switch (obj.material) {
      case Material::diffuse: direct(*hit); return;
      case Material::metallic: {
        const glm::vec3 r = optics::reflect(ray.direction, hit->normal);
        trace(spawn_ray(hit->point, r, r), depth + 1);
        return;
      }
      case Material::dielectric: {
        const float eta1 = hit->inside ? obj.ior : 1.0f;
        const float eta2 = hit->inside ? 1.0f : obj.ior;
        const glm::vec3 r = optics::reflect(ray.direction, hit->normal);
        const optics::Refraction refr = optics::refract(ray.direction, hit->normal, eta1 / eta2);
        trace(spawn_ray(hit->point, r, r), depth + 1);
        if (refr.total_internal) return;
        trace(spawn_ray(hit->point, refr.direction, refr.direction), depth + 1);
        return;
      }
    }
  }

  // Sorts each stream stably by its key (nearest: depth; shadow: light), so
  // that consecutive rays are alike, as a packet tracer wants them.
  void sort_streams() {
    sort_by_key(out_.nearest, nearest_key_);
    sort_by_key(out_.shadow, shadow_key_);
  }

 private:
  static void sort_by_key(std::vector<TraceRay>& rays, const std::vector<int>& key) {
    std::vector<std::size_t> idx(rays.size());
    for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
    std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return key[a] < key[b]; });
    std::vector<TraceRay> sorted;
    sorted.reserve(rays.size());
    for (const std::size_t i : idx) sorted.push_back(rays[i]);
    rays = std::move(sorted);
  }

  void direct(const Hit& hit) {
    int light_index = 0;
    for (const Light& light : world_.lights()) {
      const int key = light_index++;
      const LightSample s = sample_light(light, hit);
      if (s.cos_theta <= 0.0f) continue;
      out_.shadow.push_back(TraceRay{spawn_ray(hit.point, hit.normal, s.l), 0.0f, s.t_max});
      shadow_key_.push_back(key);
    }
  }

  const World& world_;
  const Scene& scene_;
  RaySet& out_;
  std::vector<int> nearest_key_;
  std::vector<int> shadow_key_;
};

}  // namespace

RaySet record_rays(const World& world, const RenderOptions& options) {
  const Scene& scene = world.scene();
  RaySet out;
  const CameraRays camera(scene);
  Recorder rec(world, out);
  const int tile = std::max(1, options.tile_size);
  for (int y0 = 0; y0 < scene.height; y0 += tile) {
    for (int x0 = 0; x0 < scene.width; x0 += tile) {
      for (int y = y0; y < std::min(y0 + tile, scene.height); ++y) {
        for (int x = x0; x < std::min(x0 + tile, scene.width); ++x) rec.trace(camera.at(x, y), 1);
      }
    }
  }
  rec.sort_streams();
  return out;
}

}  // namespace rt::bench
