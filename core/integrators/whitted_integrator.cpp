#include "core/integrators/whitted_integrator.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cassert>
#include <cmath>
#include <cstddef>
#include <limits>
#include <optional>
#include <vector>

#include "core/simd/lanes.h"
#include "core/lights/light_sample_lanes.h"
#include "core/materials/bsdf.h"
#include "core/materials/optics.h"
#include "core/materials/specular_lanes.h"

namespace rt {

WhittedIntegrator::WhittedIntegrator(const World& world, const RenderOptions& options)
    : world_(world),
      scene_(world.scene()),
      lights_(world.light_set()),
      limit_color_(options.depth_limit_color == DepthLimitColor::black ? glm::vec3(0.0f)
                                                                        : world.scene().background) {}

// A punctual light through the light seam (LightSet::sample_li): its
// intensity at the hit times the cosine, when nothing blocks it. The
// operations are sample_light's, in its order (li_batch's lanes use
// sample_light_lanes, which tests hold to the same bits).
void WhittedIntegrator::add_light(int light_index, const Hit& hit, glm::vec3& sum) {
  const LightLiSample s = lights_.sample_li(static_cast<std::size_t>(light_index), hit.point, glm::vec3(0.0f));
  const float cos_theta = glm::dot(s.wi, hit.shading);  // lighting by the shading normal (SCENE.md §5)
  if (cos_theta <= 0.0f) return;  // behind the surface: no light, no shadow ray needed
  ++rays_;
  const Ray shadow = spawn_ray(hit.point, hit.normal, s.wi);
  if (log_ != nullptr) log_->shadow(&shadow, &s.distance, 1, light_index);
  if (world_.occluded(shadow, s.distance)) return;
  sum += s.li * cos_theta;
}

// Lecture 2's direct light: the ambient term and every punctual light.
glm::vec3 WhittedIntegrator::direct(const Hit& hit) {
  glm::vec3 sum = scene_.ambient;
  const std::size_t lights = lights_.punctual().size();
  for (std::size_t i = 0; i < lights; ++i) add_light(static_cast<int>(i), hit, sum);
  return sum;
}

// Whitted's split of a delta BSDF: both lobes traced, weighted by Schlick's
// reflectance (the course's glass) or the mirror's tint.
glm::vec3 WhittedIntegrator::specular(const Ray& ray, const Hit& hit, const Bsdf& bsdf, int depth) {
  const glm::vec3 r = optics::reflect(ray.direction, bsdf.normal());
  if (bsdf.kind() == BsdfKind::mirror) return bsdf.color() * trace(spawn_ray(hit.point, r, r), depth + 1);
  const float eta1 = bsdf.eta1();
  const float eta2 = bsdf.eta2();
  const optics::Refraction refr = optics::refract(ray.direction, bsdf.normal(), eta1 / eta2);
  const glm::vec3 reflected = trace(spawn_ray(hit.point, r, r), depth + 1);
  if (refr.total_internal) return reflected;
  const float k = optics::schlick(refr.cos_theta1, eta1, eta2);
  glm::vec3 refracted = trace(spawn_ray(hit.point, refr.direction, refr.direction), depth + 1);
  if (bsdf.tints_transmission()) refracted *= bsdf.color();
  return k * reflected + (1.0f - k) * refracted;
}

glm::vec3 WhittedIntegrator::trace(const Ray& ray, int depth) {
  if (depth > scene_.ray_depth) return limit_color_;
  ++rays_;
  if (log_ != nullptr) log_->nearest(&ray, 1, depth);
  const std::optional<Hit> hit = world_.intersect(ray);
  if (!hit) return scene_.background;
  // The course's Whitted model: a non-delta BSDF is lit by the lights and
  // the ambient term as a Lambertian of its albedo; delta lobes are traced.
  const Bsdf bsdf = make_bsdf(scene_.objects[hit->object], *hit);
  if (!bsdf.is_delta()) return bsdf.color() * direct(*hit);
  return specular(ray, *hit, bsdf, depth);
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

// A batch's rays grow level by level up to this many nodes (about 600 KB of
// buffers per thread); a specular hit that would go past it is finished by
// the recursive trace() on the spot, so memory stays bounded for any depth.
constexpr std::size_t kMaxPathNodes = 4096;

// x, y and z columns of n floats each (a coordinate per lane).
struct Axes {
  explicit Axes(std::size_t n) : axis{std::vector<float>(n), std::vector<float>(n), std::vector<float>(n)} {}
  std::vector<float>& operator[](int a) { return axis[a]; }
  std::vector<float> axis[3];
};

// Per thread and reused by every batch: sized once, so nothing here
// allocates after a thread's first batch. Entries are written field by
// field: a Ray or PathNode built in a temporary and copied becomes 16-byte
// loads of 4-byte stores, which stall store forwarding on every ray.
}  // namespace

struct WhittedIntegrator::Wavefront {
  std::vector<Ray> rays = std::vector<Ray>(kMaxPathNodes);  // rays[i] is nodes[i]'s ray
  std::vector<PathNode> nodes = std::vector<PathNode>(kMaxPathNodes);
  std::size_t size = 0;                                      // nodes in use
  std::vector<std::optional<Hit>> hits = std::vector<std::optional<Hit>>(kMaxPathNodes);  // of the current level
  std::vector<glm::vec3> sums = std::vector<glm::vec3>(kMaxPathNodes);  // direct light of its diffuse hits
  // One light's shadow rays of the current level, as arrays (RayArrays):
  // origin and direction per axis, the length, the level slot each lights
  // and what it adds there when unblocked (per colour channel).
  Axes shadow_o{kMaxPathNodes};
  Axes shadow_d{kMaxPathNodes};
  std::vector<float> shadow_t = std::vector<float>(kMaxPathNodes);
  std::vector<std::uint32_t> shadow_of = std::vector<std::uint32_t>(kMaxPathNodes);
  Axes shadow_term{kMaxPathNodes};
  // The current level's diffuse hits as lanes for the lights: point, normal
  // and shadow-ray origin per axis, and the level slot; `diffuse` of them,
  // the arrays padded to whole lanes (the padding lanes are masked off).
  static constexpr std::size_t kLaneCapacity = kMaxPathNodes + lanes::F4::kWidth;
  Axes point{kLaneCapacity};
  Axes normal{kLaneCapacity};
  Axes shadow_origin{kLaneCapacity};
  std::vector<std::uint32_t> slot = std::vector<std::uint32_t>(kLaneCapacity);
  std::size_t diffuse = 0;
  // Its metallic and dielectric hits as lanes for specular_lanes(): ray
  // direction, shading normal and point per axis, the media's indices
  // (1, 1 for a metal) and the level slot; `specular` of them.
  Axes spec_d{kLaneCapacity};
  Axes spec_n{kLaneCapacity};
  Axes spec_p{kLaneCapacity};
  std::vector<float> spec_eta1 = std::vector<float>(kLaneCapacity);
  std::vector<float> spec_eta2 = std::vector<float>(kLaneCapacity);
  std::vector<std::uint32_t> spec_slot = std::vector<std::uint32_t>(kLaneCapacity);
  std::size_t specular = 0;

  // Appends a node for the ray from `origin` along `direction`; its index.
  std::uint32_t add(const glm::vec3& origin, const glm::vec3& direction) {
    rays[size].origin = origin;
    rays[size].direction = direction;
    nodes[size].kind = kLeaf;
    return static_cast<std::uint32_t>(size++);
  }
};

namespace {

// Hands a batch of shadow rays given as arrays to the query log, as Rays.
void log_shadows_to(QueryLog& log, const RayArrays& rays, const float* t_max, int n, int light) {
  std::array<Ray, RadianceIntegrator::kBatch> chunk;
  rays.copy_to(n, chunk.data());
  log.shadow(chunk.data(), t_max, n, light);
}

void set_leaf(PathNode& node, const glm::vec3& value) {
  node.value = value;
  node.kind = kLeaf;
}

}  // namespace

// li_batch's steps are split out to be read one at a time, and inlined
// into it again (each is called from one place, per level of a batch of
// 64 rays, where a call's register spills measurably cost: +2.6 % of
// practice2's instructions under callgrind without this).
#define RT_BATCH_STEP [[gnu::always_inline]] inline

// Level by level (camera rays, then every reflected and refracted ray of
// those, ...), each level's nearest hits in one intersect_n and each light's
// shadow rays of its diffuse hits in one occluded_n, then the tree is folded
// bottom-up. Every value is computed by the expressions of trace(),
// specular() and add_light(), in their order, so the result is li() bit for bit.
void WhittedIntegrator::li_batch(const Ray* rays, const PixelSample* /*ids*/, int n, glm::vec3* out) {
  assert(n >= 0 && n <= kBatch);
  thread_local Wavefront wf;
  wf.size = 0;
  for (int i = 0; i < n; ++i) wf.add(rays[i].origin, rays[i].direction);
  for (std::size_t begin = 0, depth = 1; begin < wf.size; ++depth) {
    const std::size_t end = wf.size, count = end - begin;
    if (depth > static_cast<std::size_t>(scene_.ray_depth)) {
      for (std::size_t i = begin; i < end; ++i) set_leaf(wf.nodes[i], limit_color_);
      break;
    }
    rays_ += count;
    if (log_ != nullptr) log_->nearest(&wf.rays[begin], static_cast<int>(count), static_cast<int>(depth));
    world_.intersect_n(&wf.rays[begin], static_cast<int>(count), wf.hits.data());
    sort_level(wf, begin, count);
    spawn_specular(wf, begin, static_cast<int>(depth));
    if (wf.diffuse > 0) light_diffuse(wf, begin, count);
    begin = end;
  }
  fold(wf);
  for (int i = 0; i < n; ++i) out[i] = wf.nodes[static_cast<std::size_t>(i)].value;
}

// The level's hits by their BSDF (core/materials/bsdf.h): misses become
// leaves, non-delta hits go into the lanes for the lights, delta hits into
// the lanes for specular_lanes().
RT_BATCH_STEP void WhittedIntegrator::sort_level(Wavefront& wf, std::size_t begin, std::size_t count) const {
  wf.diffuse = 0;
  wf.specular = 0;
  for (std::size_t j = 0; j < count; ++j) {
    PathNode& node = wf.nodes[begin + j];
    const std::optional<Hit>& hit = wf.hits[j];
    if (!hit) {
      set_leaf(node, scene_.background);
      continue;
    }
    const Bsdf bsdf = make_bsdf(scene_.objects[hit->object], *hit);
    node.object = hit->object;
    if (!bsdf.is_delta()) {
      node.kind = kDiffuse;
      wf.sums[j] = scene_.ambient;
      // The shadow rays' origin is spawn_ray(point, normal, l).origin for every light.
      const glm::vec3 o = spawn_ray(hit->point, hit->normal, hit->normal).origin;
      for (int a = 0; a < 3; ++a) {
        wf.point[a][wf.diffuse] = hit->point[a];
        wf.normal[a][wf.diffuse] = bsdf.normal()[a];  // lighting: the shading normal
        wf.shadow_origin[a][wf.diffuse] = o[a];
      }
      wf.slot[wf.diffuse++] = static_cast<std::uint32_t>(j);
      continue;
    }
    const glm::vec3& d = wf.rays[begin + j].direction;
    const std::size_t q = wf.specular++;
    for (int a = 0; a < 3; ++a) {
      wf.spec_d[a][q] = d[a];
      wf.spec_n[a][q] = bsdf.normal()[a];
      wf.spec_p[a][q] = hit->point[a];
    }
    wf.spec_eta1[q] = bsdf.eta1();
    wf.spec_eta2[q] = bsdf.eta2();
    wf.spec_slot[q] = static_cast<std::uint32_t>(j);
    // Which fold the node gets, unless total internal reflection makes it kTotalInner.
    node.kind = bsdf.kind() == BsdfKind::mirror ? kMetal : bsdf.tints_transmission() ? kGlassOutside : kGlassInside;
  }
}

// The delta hits' new rays, in hit order (so the nodes are those the scalar
// loop would append): specular_lanes() four hits at a time. A hit past the
// node budget is finished by the recursive specular() on the spot.
RT_BATCH_STEP void WhittedIntegrator::spawn_specular(Wavefront& wf, std::size_t begin, int depth) {
  for (std::size_t i = 0; i < wf.specular; i += lanes::F4::kWidth) {
    lanes::F4 d[3], nrm[3], p[3];
    for (int a = 0; a < 3; ++a) {
      d[a] = lanes::F4{_mm_loadu_ps(&wf.spec_d[a][i])};
      nrm[a] = lanes::F4{_mm_loadu_ps(&wf.spec_n[a][i])};
      p[a] = lanes::F4{_mm_loadu_ps(&wf.spec_p[a][i])};
    }
    const SpecularArrays sl = to_arrays(specular_lanes(d, nrm, p, lanes::F4{_mm_loadu_ps(&wf.spec_eta1[i])},
                                                       lanes::F4{_mm_loadu_ps(&wf.spec_eta2[i])}));
    const std::size_t valid = std::min<std::size_t>(lanes::F4::kWidth, wf.specular - i);
    for (std::size_t lane = 0; lane < valid; ++lane) {
      const std::size_t j = wf.spec_slot[i + lane];
      PathNode& node = wf.nodes[begin + j];
      if (wf.size + 2 > kMaxPathNodes) {
        const Hit& hit = *wf.hits[j];
        set_leaf(node, specular(wf.rays[begin + j], hit, make_bsdf(scene_.objects[hit.object], hit), depth));
        continue;
      }
      node.child = wf.add(glm::vec3(sl.reflected_origin[0][lane], sl.reflected_origin[1][lane],
                                    sl.reflected_origin[2][lane]),
                          glm::vec3(sl.reflected[0][lane], sl.reflected[1][lane], sl.reflected[2][lane]));
      if (node.kind == kMetal) continue;  // sort_level's choice from the BSDF
      if ((sl.total_internal >> lane) & 1) {
        node.kind = kTotalInner;
        continue;
      }
      node.k = sl.k[lane];
      wf.add(glm::vec3(sl.refracted_origin[0][lane], sl.refracted_origin[1][lane], sl.refracted_origin[2][lane]),
             glm::vec3(sl.refracted[0][lane], sl.refracted[1][lane], sl.refracted[2][lane]));
    }
  }
}

// Each light's term at the level's diffuse hits, then their values.
RT_BATCH_STEP void WhittedIntegrator::light_diffuse(Wavefront& wf, std::size_t begin, std::size_t count) {
  const std::vector<Light>& lights = lights_.punctual();
  for (std::size_t light_index = 0; light_index < lights.size(); ++light_index) {
    const std::size_t shadows = gather_shadow_rays(wf, lights[light_index]);
    rays_ += shadows;
    add_unblocked(wf, shadows, static_cast<int>(light_index));
  }
  for (std::size_t j = 0; j < count; ++j) {
    PathNode& node = wf.nodes[begin + j];
    if (node.kind == kDiffuse) set_leaf(node, scene_.objects[node.object].color * wf.sums[j]);
  }
}

// sample_light() of four diffuse hits at a time; a shadow ray for each one
// not behind its surface, in hit order (the scalar test: cos_theta <= 0
// skips, so a NaN keeps its ray). The number of shadow rays.
RT_BATCH_STEP std::size_t WhittedIntegrator::gather_shadow_rays(Wavefront& wf, const Light& light) {
  std::size_t shadows = 0;
  for (std::size_t i = 0; i < wf.diffuse; i += lanes::F4::kWidth) {
    lanes::F4 p[3], nrm[3];
    for (int a = 0; a < 3; ++a) {
      p[a] = lanes::F4{_mm_loadu_ps(&wf.point[a][i])};
      nrm[a] = lanes::F4{_mm_loadu_ps(&wf.normal[a][i])};
    }
    const LightSampleLanes ls = sample_light_lanes(light, p, nrm);
    const std::size_t valid = std::min<std::size_t>(lanes::F4::kWidth, wf.diffuse - i);
    unsigned keep = ~static_cast<unsigned>(movemask(le(ls.cos_theta, lanes::F4::zero()))) & ((1u << valid) - 1u);
    if (keep == 0) continue;
    if (keep == 0xfu) {
      // All four kept: each array's four lanes in one store.
      for (int a = 0; a < 3; ++a) {
        _mm_storeu_ps(&wf.shadow_o[a][shadows], _mm_loadu_ps(&wf.shadow_origin[a][i]));
        _mm_storeu_ps(&wf.shadow_d[a][shadows], ls.l[a].v);
        _mm_storeu_ps(&wf.shadow_term[a][shadows], ls.term[a].v);
      }
      _mm_storeu_ps(&wf.shadow_t[shadows], ls.t_max.v);
      _mm_storeu_si128(reinterpret_cast<__m128i*>(&wf.shadow_of[shadows]),
                       _mm_loadu_si128(reinterpret_cast<const __m128i*>(&wf.slot[i])));
      shadows += 4;
      continue;
    }
    alignas(16) float l[3][4], t_max[4], term[3][4];
    for (int a = 0; a < 3; ++a) {
      _mm_store_ps(l[a], ls.l[a].v);
      _mm_store_ps(term[a], ls.term[a].v);
    }
    _mm_store_ps(t_max, ls.t_max.v);
    for (; keep != 0; keep &= keep - 1) {
      const int lane = std::countr_zero(keep);
      const std::size_t h = i + static_cast<std::size_t>(lane);
      for (int a = 0; a < 3; ++a) {
        wf.shadow_o[a][shadows] = wf.shadow_origin[a][h];
        wf.shadow_d[a][shadows] = l[a][lane];
        wf.shadow_term[a][shadows] = term[a][lane];
      }
      wf.shadow_t[shadows] = t_max[lane];
      wf.shadow_of[shadows] = wf.slot[h];
      ++shadows;
    }
  }
  return shadows;
}

// The shadow rays in occluded_n batches; each unblocked one adds its term.
RT_BATCH_STEP void WhittedIntegrator::add_unblocked(Wavefront& wf, std::size_t shadows, int light_index) {
  std::array<bool, kBatch> blocked;
  for (std::size_t s0 = 0; s0 < shadows; s0 += kBatch) {
    const int m = static_cast<int>(std::min<std::size_t>(kBatch, shadows - s0));
    RayArrays batch;
    for (int a = 0; a < 3; ++a) {
      batch.origin[a] = &wf.shadow_o[a][s0];
      batch.direction[a] = &wf.shadow_d[a][s0];
    }
    if (log_ != nullptr) log_shadows_to(*log_, batch, &wf.shadow_t[s0], m, light_index);
    world_.occluded_n(batch, &wf.shadow_t[s0], m, blocked.data());
    for (int q = 0; q < m; ++q) {
      if (blocked[static_cast<std::size_t>(q)]) continue;
      const std::size_t at = s0 + static_cast<std::size_t>(q);
      wf.sums[wf.shadow_of[at]] += glm::vec3(wf.shadow_term[0][at], wf.shadow_term[1][at], wf.shadow_term[2][at]);
    }
  }
}

// Every node after its children: the specular values from their children's.
// The tints are the objects' colours, which is what make_bsdf gives the
// course's mirror and glass (read per object so that a node stays small).
RT_BATCH_STEP void WhittedIntegrator::fold(Wavefront& wf) const {
  for (std::size_t i = wf.size; i-- > 0;) {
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
}

}  // namespace rt
