#include "core/integrators/path_integrator.h"

#include <numbers>

#include <glm/geometric.hpp>

#include "core/sampling/cosine_sampling.h"
#include "core/materials/optics.h"
#include "core/sampling/rng.h"
#include "core/accel/world.h"

namespace rt {

PathIntegrator::PathIntegrator(const World& world, const RenderOptions& options)
    : world_(world), scene_(world.scene()), lights_(world.scene()), seed_(options.seed) {}

// Each bounce: the live paths' rays in one intersect_n; each hit adds its
// emission times the path's throughput, then picks the next ray (or ends
// the path). A path ends when its ray escapes (adding the background), when
// the next ray would be past RAY_DEPTH (black), when a diffuse sample points
// below the surface (its cosine term is 0), or when its throughput is 0 (a
// black surface: nothing it gathers could count).
void PathIntegrator::li_batch(const Ray* rays, const PixelSample* ids, int n, glm::vec3* out) {
  int live = n;
  for (int i = 0; i < n; ++i) {
    sum_[i] = glm::vec3(0.0f);
    throughput_[i] = glm::vec3(1.0f);
    ids_[i] = ids[i];
    live_[i] = static_cast<std::uint8_t>(i);
    rays_buf_[i] = rays[i];
  }
  const std::vector<Object>& objects = scene_.objects;
  const bool mis = light_sampling_ && !lights_.empty();
  for (int depth = 1; live > 0; ++depth) {
    rays_ += static_cast<std::uint64_t>(live);
    world_.intersect_n(rays_buf_.data(), live, hits_.data());
    const bool last = depth >= scene_.ray_depth;  // no ray may follow this one
    int next = 0;
    for (int k = 0; k < live; ++k) {
      const int i = live_[k];
      const std::optional<Hit>& hit = hits_[k];
      if (!hit) {
        sum_[i] += throughput_[i] * scene_.background;
        continue;
      }
      const Object& obj = objects[hit->object];
      sum_[i] += throughput_[i] * obj.emission;
      if (last) continue;
      const PixelSample& id = ids_[i];
      CounterRng rng(seed_, id.x, id.y, id.sample);
      rng.seek(kFirstDimension + static_cast<std::uint32_t>(depth - 1) * kDimensionsPerBounce);
      const glm::vec3 d = rays_buf_[k].direction;
      glm::vec3 beta = throughput_[i];
      Ray ray;
      if (obj.material == Material::diffuse) {
        const glm::vec3& nrm = hit->shading;  // lighting: the shading normal; offsets: the geometric one
        const Ray probe = spawn_ray(hit->point, hit->normal, hit->normal);  // the origin every direction leaves from
        const float choice = rng.uniform();
        float u[4];
        for (float& v : u) v = rng.uniform();
        glm::vec3 w;
        float weight;  // brdf * cos / pdf without the colour
        if (!mis) {
          w = cosine_direction(nrm, u[2], u[3]);
          weight = 1.0f;  // (1 / pi) cos / (cos / pi)
        } else {
          const bool towards_light = choice >= 0.5f;
          w = towards_light ? lights_.sample(probe.origin, u) : cosine_direction(nrm, u[2], u[3]);
          const float cos_w = glm::dot(w, nrm);
          if (!(cos_w > 0.0f)) continue;  // below the surface: the term is 0
          const float light_pdf = lights_.pdf(probe.origin, w);
          // A direction aimed at a point on a light's silhouette can miss it
          // by a rounding (density 0 here) and still hit it in the World:
          // its exact density is unbounded there, so its weight is 0, not
          // the cosine-only 2 (which made practice3_2's distant floor 3x too
          // bright).
          if (towards_light && !(light_pdf > 0.0f)) continue;
          const float pdf = 0.5f * cos_w * std::numbers::inv_pi_v<float> + 0.5f * light_pdf;
          weight = cos_w * std::numbers::inv_pi_v<float> / pdf;
        }
        beta *= obj.color * weight;
        ray = Ray{probe.origin, w};
      } else if (obj.material == Material::metallic) {
        const glm::vec3 r = optics::reflect(d, hit->shading);
        beta *= obj.color;
        ray = spawn_ray(hit->point, r, r);
      } else {
        // One of the two rays, reflection with probability R: the estimator
        // R L_r / R + (1 - R) L_t / (1 - R) keeps the mean of Whitted's sum.
        const float eta1 = hit->inside ? obj.ior : 1.0f;
        const float eta2 = hit->inside ? 1.0f : obj.ior;
        const optics::Refraction refr = optics::refract(d, hit->shading, eta1 / eta2);
        const float u = rng.uniform();
        if (refr.total_internal || u < optics::schlick(refr.cos_theta1, eta1, eta2)) {
          const glm::vec3 r = optics::reflect(d, hit->shading);
          ray = spawn_ray(hit->point, r, r);
        } else {
          if (!hit->inside) beta *= obj.color;
          ray = spawn_ray(hit->point, refr.direction, refr.direction);
        }
      }
      if (beta == glm::vec3(0.0f)) continue;
      throughput_[i] = beta;
      // next <= k: slot k has been read already.
      rays_buf_[next] = ray;
      live_[next] = static_cast<std::uint8_t>(i);
      ++next;
    }
    live = next;
  }
  for (int i = 0; i < n; ++i) out[i] = sum_[i];
}

}  // namespace rt
