#include "core/integrators/path_integrator.h"

#include <numbers>

#include <glm/geometric.hpp>

#include "core/materials/bsdf.h"
#include "core/sampling/rng.h"
#include "core/accel/world.h"

namespace rt {

PathIntegrator::PathIntegrator(const World& world, const RenderOptions& options)
    : world_(world), scene_(world.scene()), lights_(world.light_set().area()), seed_(options.seed) {}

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
      // The material seam (core/materials/bsdf.h): a delta lobe is followed
      // as sampled; any other lobe by the mixture of its own sampling and
      // light sampling, weighted by the mixture's density (one-sample MIS,
      // the balance heuristic of the two).
      const Bsdf bsdf = make_bsdf(obj, *hit);
      Ray ray;
      if (bsdf.is_delta()) {
        const BsdfSample s = bsdf.sample(d, rng.uniform(), glm::vec2(0.0f));
        beta *= s.weight;
        ray = spawn_ray(hit->point, s.wi, s.wi);
      } else {
        const glm::vec3& nrm = bsdf.normal();  // lighting: the shading normal; offsets: the geometric one
        const Ray probe = spawn_ray(hit->point, hit->normal, hit->normal);  // the origin every direction leaves from
        const float choice = rng.uniform();
        float u[4];
        for (float& v : u) v = rng.uniform();
        glm::vec3 w;
        if (!mis) {
          const BsdfSample s = bsdf.sample(d, 0.0f, glm::vec2(u[2], u[3]));
          w = s.wi;
          beta *= s.weight;
        } else {
          const bool towards_light = choice >= 0.5f;
          w = towards_light ? lights_.sample(probe.origin, u) : bsdf.sample(d, 0.0f, glm::vec2(u[2], u[3])).wi;
          const float cos_w = glm::dot(w, nrm);
          if (!(cos_w > 0.0f)) continue;  // below the surface: the term is 0
          const float light_pdf = lights_.pdf(probe.origin, w);
          // A direction aimed at a point on a light's silhouette can miss it
          // by a rounding (density 0 here) and still hit it in the World:
          // its exact density is unbounded there, so its weight is 0, not
          // the BSDF-only 2 (which made practice3_2's distant floor 3x too
          // bright).
          if (towards_light && !(light_pdf > 0.0f)) continue;
          const float pdf = 0.5f * bsdf.pdf_at_cos(cos_w) + 0.5f * light_pdf;
          beta *= bsdf.weight_at_cos(cos_w, pdf);
        }
        ray = Ray{probe.origin, w};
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
