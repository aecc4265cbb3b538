#include "bench/trace_embree.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include <glm/gtc/quaternion.hpp>

#include "core/shapes.h"

namespace rt::bench {
namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

// One object prepared exactly as World prepares it, so both tracers run the
// same per-shape arithmetic and agree to the bit on most rays.
struct Prepared {
  glm::mat3 to_local{1.0f};
  glm::vec3 position{0.0f};
  glm::vec3 size{1.0f};  // plane: unit world normal; ellipsoid: 1 / radii; box: half sizes
  ShapeType shape = ShapeType::ellipsoid;
  std::uint32_t index = 0;  // into Scene::objects
};

float prim_t(const Prepared& p, const Ray& ray, Interval range) {
  const glm::vec3 o_w = ray.origin - p.position;
  switch (p.shape) {
    case ShapeType::plane: return shapes::intersect_plane(p.size, o_w, ray.direction, range);
    case ShapeType::ellipsoid:
      return shapes::intersect_ellipsoid(p.size, p.to_local * o_w, p.to_local * ray.direction, range);
    case ShapeType::box:
      return shapes::intersect_box(p.size, p.to_local * o_w, 1.0f / (p.to_local * ray.direction), range);
  }
  return shapes::kMiss;
}

void bounds_fn(const RTCBoundsFunctionArguments* args) {
  const auto* prims = static_cast<const Prepared*>(args->geometryUserPtr);
  const Prepared& p = prims[args->primID];
  const glm::mat3 to_world = glm::transpose(p.to_local);
  glm::vec3 e;
  for (int i = 0; i < 3; ++i) {
    float s = 0.0f;
    for (int j = 0; j < 3; ++j) {
      if (p.shape == ShapeType::ellipsoid) {
        const float r = to_world[j][i] / p.size[j];  // size holds 1 / radii
        s += r * r;
      } else {
        s += std::fabs(to_world[j][i]) * p.size[j];
      }
    }
    e[i] = p.shape == ShapeType::ellipsoid ? std::sqrt(s) : s;
  }
  // Padded like World's boxes, so float error in the object-space test never
  // falls outside the box.
  e += 1e-4f * std::max({e.x, e.y, e.z}) + 1e-4f;
  RTCBounds* b = args->bounds_o;
  b->lower_x = p.position.x - e.x;
  b->lower_y = p.position.y - e.y;
  b->lower_z = p.position.z - e.z;
  b->upper_x = p.position.x + e.x;
  b->upper_y = p.position.y + e.y;
  b->upper_z = p.position.z + e.z;
}

void intersect_fn(const RTCIntersectFunctionNArguments* args) {
  const auto* prims = static_cast<const Prepared*>(args->geometryUserPtr);
  const Prepared& p = prims[args->primID];
  const unsigned n = args->N;
  RTCRayN* rays = RTCRayHitN_RayN(args->rayhit, n);
  RTCHitN* hits = RTCRayHitN_HitN(args->rayhit, n);
  for (unsigned i = 0; i < n; ++i) {
    if (args->valid[i] == 0) continue;
    const Ray r{{RTCRayN_org_x(rays, n, i), RTCRayN_org_y(rays, n, i), RTCRayN_org_z(rays, n, i)},
                {RTCRayN_dir_x(rays, n, i), RTCRayN_dir_y(rays, n, i), RTCRayN_dir_z(rays, n, i)}};
    float& t_far = RTCRayN_tfar(rays, n, i);
    const float t = prim_t(p, r, Interval{RTCRayN_tnear(rays, n, i), t_far});
    if (t < t_far) {
      t_far = t;
      RTCHitN_Ng_x(hits, n, i) = 0.0f;  // the normal is not compared: make_hit's job
      RTCHitN_Ng_y(hits, n, i) = 0.0f;
      RTCHitN_Ng_z(hits, n, i) = 0.0f;
      RTCHitN_u(hits, n, i) = 0.0f;
      RTCHitN_v(hits, n, i) = 0.0f;
      RTCHitN_primID(hits, n, i) = args->primID;
      RTCHitN_geomID(hits, n, i) = args->geomID;
      RTCHitN_instID(hits, n, i, 0) = RTC_INVALID_GEOMETRY_ID;
    }
  }
}

void occluded_fn(const RTCOccludedFunctionNArguments* args) {
  const auto* prims = static_cast<const Prepared*>(args->geometryUserPtr);
  const Prepared& p = prims[args->primID];
  const unsigned n = args->N;
  RTCRayN* rays = args->ray;
  for (unsigned i = 0; i < n; ++i) {
    if (args->valid[i] == 0) continue;
    const Ray r{{RTCRayN_org_x(rays, n, i), RTCRayN_org_y(rays, n, i), RTCRayN_org_z(rays, n, i)},
                {RTCRayN_dir_x(rays, n, i), RTCRayN_dir_y(rays, n, i), RTCRayN_dir_z(rays, n, i)}};
    float& t_far = RTCRayN_tfar(rays, n, i);
    if (prim_t(p, r, Interval{RTCRayN_tnear(rays, n, i), t_far}) < t_far) t_far = -kInf;
  }
}

}  // namespace

struct EmbreeTracer::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<Prepared> planes;
  std::vector<Prepared> bounded;  // primID -> object

  // The nearest plane hit in (t_min, t_max), as World tests its planes.
  void nearest_plane(const TraceRay& r, float& t, std::uint32_t& object) const {
    for (const Prepared& p : planes) {
      const float tp = prim_t(p, r.ray, Interval{r.t_min, t});
      if (tp < t) {
        t = tp;
        object = p.index;
      }
    }
  }
  [[nodiscard]] bool plane_blocks(const TraceRay& r) const {
    for (const Prepared& p : planes) {
      if (prim_t(p, r.ray, Interval{0.0f, r.t_max}) < r.t_max) return true;
    }
    return false;
  }
};

EmbreeTracer::EmbreeTracer(const Scene& scene) : impl_(std::make_unique<Impl>()) {
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const Object& o = scene.objects[i];
    const glm::mat3 to_world = glm::mat3_cast(glm::normalize(o.rotation));
    Prepared p;
    p.to_local = glm::transpose(to_world);
    p.position = o.position;
    p.shape = o.shape;
    p.index = static_cast<std::uint32_t>(i);
    switch (o.shape) {
      case ShapeType::plane: p.size = glm::normalize(to_world * o.size); break;
      case ShapeType::ellipsoid: p.size = 1.0f / o.size; break;
      case ShapeType::box: p.size = o.size; break;
    }
    (o.shape == ShapeType::plane ? impl_->planes : impl_->bounded).push_back(p);
  }
  // One build thread: the build is not timed, and idle TBB workers would
  // compete with the timed single-threaded traces.
  impl_->device = rtcNewDevice("threads=1");
  if (impl_->device == nullptr) throw std::runtime_error("rtcNewDevice failed");
  impl_->scene = rtcNewScene(impl_->device);
  rtcSetSceneBuildQuality(impl_->scene, RTC_BUILD_QUALITY_HIGH);
  if (!impl_->bounded.empty()) {
    RTCGeometry g = rtcNewGeometry(impl_->device, RTC_GEOMETRY_TYPE_USER);
    rtcSetGeometryUserPrimitiveCount(g, static_cast<unsigned>(impl_->bounded.size()));
    rtcSetGeometryUserData(g, impl_->bounded.data());
    rtcSetGeometryBoundsFunction(g, bounds_fn, nullptr);
    rtcSetGeometryIntersectFunction(g, intersect_fn);
    rtcSetGeometryOccludedFunction(g, occluded_fn);
    rtcCommitGeometry(g);
    rtcAttachGeometry(impl_->scene, g);
    rtcReleaseGeometry(g);
  }
  rtcCommitScene(impl_->scene);
}

EmbreeTracer::~EmbreeTracer() {
  if (impl_->scene != nullptr) rtcReleaseScene(impl_->scene);
  if (impl_->device != nullptr) rtcReleaseDevice(impl_->device);
}

void EmbreeTracer::trace1(const RaySet& rays, TraceAnswers& out) const {
  const Impl& im = *impl_;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  for (std::size_t i = 0; i < rays.nearest.size(); ++i) {
    const TraceRay& r = rays.nearest[i];
    float t = r.t_max;
    std::uint32_t object = kMissed;
    im.nearest_plane(r, t, object);
    RTCRayHit rh;
    rh.ray.org_x = r.ray.origin.x;
    rh.ray.org_y = r.ray.origin.y;
    rh.ray.org_z = r.ray.origin.z;
    rh.ray.dir_x = r.ray.direction.x;
    rh.ray.dir_y = r.ray.direction.y;
    rh.ray.dir_z = r.ray.direction.z;
    rh.ray.tnear = r.t_min;
    rh.ray.tfar = t;
    rh.ray.time = 0.0f;
    rh.ray.mask = 0xffffffffu;
    rh.ray.id = 0;
    rh.ray.flags = 0;
    rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
    rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
    rtcIntersect1(im.scene, &ctx, &rh);
    if (rh.hit.geomID != RTC_INVALID_GEOMETRY_ID) {
      t = rh.ray.tfar;
      object = im.bounded[rh.hit.primID].index;
    }
    out.object[i] = object;
    out.t[i] = object == kMissed ? 0.0f : t;
  }
  for (std::size_t i = 0; i < rays.shadow.size(); ++i) {
    const TraceRay& r = rays.shadow[i];
    if (im.plane_blocks(r)) {
      out.blocked[i] = 1;
      continue;
    }
    RTCRay ray;
    ray.org_x = r.ray.origin.x;
    ray.org_y = r.ray.origin.y;
    ray.org_z = r.ray.origin.z;
    ray.dir_x = r.ray.direction.x;
    ray.dir_y = r.ray.direction.y;
    ray.dir_z = r.ray.direction.z;
    ray.tnear = 0.0f;
    ray.tfar = r.t_max;
    ray.time = 0.0f;
    ray.mask = 0xffffffffu;
    ray.id = 0;
    ray.flags = 0;
    rtcOccluded1(im.scene, &ctx, &ray);
    out.blocked[i] = ray.tfar < 0.0f ? 1 : 0;
  }
}

void EmbreeTracer::trace8(const RaySet& rays, TraceAnswers& out) const {
  const Impl& im = *impl_;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(32) int valid[8];
  alignas(32) RTCRayHit8 rh;
  alignas(32) std::uint32_t plane_object[8];
  const std::size_t nn = rays.nearest.size();
  for (std::size_t base = 0; base < nn; base += 8) {
    const int lanes = static_cast<int>(std::min<std::size_t>(8, nn - base));
    for (int k = 0; k < 8; ++k) {
      valid[k] = k < lanes ? -1 : 0;
      if (k >= lanes) continue;
      const TraceRay& r = rays.nearest[base + k];
      float t = r.t_max;
      plane_object[k] = kMissed;
      im.nearest_plane(r, t, plane_object[k]);
      rh.ray.org_x[k] = r.ray.origin.x;
      rh.ray.org_y[k] = r.ray.origin.y;
      rh.ray.org_z[k] = r.ray.origin.z;
      rh.ray.dir_x[k] = r.ray.direction.x;
      rh.ray.dir_y[k] = r.ray.direction.y;
      rh.ray.dir_z[k] = r.ray.direction.z;
      rh.ray.tnear[k] = r.t_min;
      rh.ray.tfar[k] = t;
      rh.ray.time[k] = 0.0f;
      rh.ray.mask[k] = 0xffffffffu;
      rh.ray.id[k] = 0;
      rh.ray.flags[k] = 0;
      rh.hit.geomID[k] = RTC_INVALID_GEOMETRY_ID;
      rh.hit.instID[0][k] = RTC_INVALID_GEOMETRY_ID;
    }
    rtcIntersect8(valid, im.scene, &ctx, &rh);
    for (int k = 0; k < lanes; ++k) {
      std::uint32_t object = plane_object[k];
      if (rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID) object = im.bounded[rh.hit.primID[k]].index;
      out.object[base + k] = object;
      out.t[base + k] = object == kMissed ? 0.0f : rh.ray.tfar[k];
    }
  }
  alignas(32) RTCRay8 ray;
  const std::size_t ns = rays.shadow.size();
  for (std::size_t base = 0; base < ns; base += 8) {
    const int lanes = static_cast<int>(std::min<std::size_t>(8, ns - base));
    int live = 0;
    for (int k = 0; k < 8; ++k) {
      valid[k] = 0;
      if (k >= lanes) continue;
      const TraceRay& r = rays.shadow[base + k];
      if (im.plane_blocks(r)) {
        out.blocked[base + k] = 1;
        continue;
      }
      valid[k] = -1;
      ++live;
      ray.org_x[k] = r.ray.origin.x;
      ray.org_y[k] = r.ray.origin.y;
      ray.org_z[k] = r.ray.origin.z;
      ray.dir_x[k] = r.ray.direction.x;
      ray.dir_y[k] = r.ray.direction.y;
      ray.dir_z[k] = r.ray.direction.z;
      ray.tnear[k] = 0.0f;
      ray.tfar[k] = r.t_max;
      ray.time[k] = 0.0f;
      ray.mask[k] = 0xffffffffu;
      ray.id[k] = 0;
      ray.flags[k] = 0;
    }
    if (live == 0) continue;
    rtcOccluded8(valid, im.scene, &ctx, &ray);
    for (int k = 0; k < lanes; ++k) {
      if (valid[k] != 0) out.blocked[base + k] = ray.tfar[k] < 0.0f ? 1 : 0;
    }
  }
}

}  // namespace rt::bench
