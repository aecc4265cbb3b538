#include "bench/trace_embree.h"

#include <embree3/rtcore.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>
#include <vector>

#include <glm/gtc/quaternion.hpp>

#include "core/geometry/shapes.h"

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
    case ShapeType::triangle:
    case ShapeType::mesh: break;  // Embree's own triangles, never a Prepared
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


// What a geometry ID stands for.
struct GeometryRole {
  enum Kind : std::uint8_t { bounded, loose_triangles, mesh } kind = bounded;
  std::uint32_t object = 0;  // mesh: the object it places
};

// Net bytes Embree holds, from its memory monitor callback (any thread).
bool count_bytes(void* user, ssize_t bytes, bool /*post*/) {
  static_cast<std::atomic<long long>*>(user)->fetch_add(bytes, std::memory_order_relaxed);
  return true;
}

// Packet widths' Embree types and calls.
template <int N>
struct Packet;
template <>
struct Packet<8> {
  using RayHit = RTCRayHit8;
  using Ray = RTCRay8;
  static void intersect(const int* valid, RTCScene s, RTCIntersectContext* c, RayHit* r) {
    rtcIntersect8(valid, s, c, r);
  }
  static void occluded(const int* valid, RTCScene s, RTCIntersectContext* c, Ray* r) { rtcOccluded8(valid, s, c, r); }
};
template <>
struct Packet<16> {
  using RayHit = RTCRayHit16;
  using Ray = RTCRay16;
  static void intersect(const int* valid, RTCScene s, RTCIntersectContext* c, RayHit* r) {
    rtcIntersect16(valid, s, c, r);
  }
  static void occluded(const int* valid, RTCScene s, RTCIntersectContext* c, Ray* r) {
    rtcOccluded16(valid, s, c, r);
  }
};

}  // namespace

struct EmbreeTracer::Impl {
  RTCDevice device = nullptr;
  RTCScene scene = nullptr;
  std::vector<Prepared> planes;
  std::vector<Prepared> bounded;  // primID of the user geometry -> object
  std::vector<GeometryRole> roles;  // by geometry ID
  std::vector<std::uint32_t> loose_object;  // primID of the loose triangles -> object
  // World-space vertices Embree reads (shared buffers, padded by one float
  // for its 16-byte loads); loose triangles' index buffer.
  std::vector<std::vector<float>> vertices;
  std::vector<std::uint32_t> loose_indices;
  std::atomic<long long> bytes{0};
  double commit_ms = 0.0;
  std::size_t build_bytes = 0;
  std::size_t triangles = 0;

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
  // The object and primitive of an Embree hit.
  void resolve(unsigned geom, unsigned prim, std::uint32_t& object, std::uint32_t& primitive) const {
    const GeometryRole& g = roles[geom];
    switch (g.kind) {
      case GeometryRole::bounded: object = bounded[prim].index; primitive = 0; return;
      case GeometryRole::loose_triangles: object = loose_object[prim]; primitive = 0; return;
      case GeometryRole::mesh: object = g.object; primitive = prim; return;
    }
  }
  void attach_triangles(std::vector<float> world, const std::uint32_t* indices, std::size_t count,
                        GeometryRole role) {
    world.resize(world.size() + 4, 0.0f);
    vertices.push_back(std::move(world));
    const std::vector<float>& v = vertices.back();
    RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, v.data(), 0, 3 * sizeof(float),
                               (v.size() - 4) / 3);
    rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, indices, 0, 3 * sizeof(std::uint32_t),
                               count);
    rtcCommitGeometry(g);
    const unsigned id = rtcAttachGeometry(scene, g);
    rtcReleaseGeometry(g);
    if (roles.size() <= id) roles.resize(id + 1);
    roles[id] = role;
    triangles += count;
  }
};

EmbreeTracer::EmbreeTracer(const Scene& scene, int build_threads, double (*clock_ms)())
    : impl_(std::make_unique<Impl>()) {
  Impl& im = *impl_;
  std::vector<float> loose;  // world-space vertices of the TRIANGLE objects
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const Object& o = scene.objects[i];
    const glm::quat q = glm::normalize(o.rotation);
    const glm::mat3 to_world = glm::mat3_cast(q);
    if (o.shape == ShapeType::triangle) {
      for (const glm::vec3& v : o.vertices) {
        const glm::vec3 w = o.position + to_world * v;
        loose.insert(loose.end(), {w.x, w.y, w.z});
      }
      im.loose_object.push_back(static_cast<std::uint32_t>(i));
      continue;
    }
    if (o.shape == ShapeType::mesh) continue;  // after the device exists, below
    Prepared p;
    p.to_local = glm::transpose(to_world);
    p.position = o.position;
    p.shape = o.shape;
    p.index = static_cast<std::uint32_t>(i);
    switch (o.shape) {
      case ShapeType::plane: p.size = glm::normalize(to_world * o.size); break;
      case ShapeType::ellipsoid: p.size = 1.0f / o.size; break;
      case ShapeType::box: p.size = o.size; break;
      case ShapeType::triangle:
      case ShapeType::mesh: break;
    }
    (o.shape == ShapeType::plane ? im.planes : im.bounded).push_back(p);
  }
  const std::string config = "threads=" + std::to_string(std::max(1, build_threads));
  im.device = rtcNewDevice(config.c_str());
  if (im.device == nullptr) throw std::runtime_error("rtcNewDevice failed");
  rtcSetDeviceMemoryMonitorFunction(im.device, count_bytes, &im.bytes);
  im.scene = rtcNewScene(im.device);
  rtcSetSceneBuildQuality(im.scene, RTC_BUILD_QUALITY_HIGH);
  if (!im.bounded.empty()) {
    RTCGeometry g = rtcNewGeometry(im.device, RTC_GEOMETRY_TYPE_USER);
    rtcSetGeometryUserPrimitiveCount(g, static_cast<unsigned>(im.bounded.size()));
    rtcSetGeometryUserData(g, im.bounded.data());
    rtcSetGeometryBoundsFunction(g, bounds_fn, nullptr);
    rtcSetGeometryIntersectFunction(g, intersect_fn);
    rtcSetGeometryOccludedFunction(g, occluded_fn);
    rtcCommitGeometry(g);
    const unsigned id = rtcAttachGeometry(im.scene, g);
    rtcReleaseGeometry(g);
    if (im.roles.size() <= id) im.roles.resize(id + 1);
    im.roles[id] = GeometryRole{GeometryRole::bounded, 0};
  }
  if (!im.loose_object.empty()) {
    im.loose_indices.resize(3 * im.loose_object.size());
    for (std::size_t k = 0; k < im.loose_indices.size(); ++k) im.loose_indices[k] = static_cast<std::uint32_t>(k);
    im.attach_triangles(std::move(loose), im.loose_indices.data(), im.loose_object.size(),
                        GeometryRole{GeometryRole::loose_triangles, 0});
  }
  for (std::size_t i = 0; i < scene.objects.size(); ++i) {
    const Object& o = scene.objects[i];
    if (o.shape != ShapeType::mesh || o.mesh >= scene.meshes.size() || !scene.meshes[o.mesh]) continue;
    const Mesh& m = *scene.meshes[o.mesh];
    const glm::mat3 to_world = glm::mat3_cast(glm::normalize(o.rotation)) * o.linear;
    std::vector<float> world;
    world.reserve(3 * m.positions.size() + 4);
    for (const glm::vec3& p : m.positions) {
      const glm::vec3 w = o.position + to_world * p;
      world.insert(world.end(), {w.x, w.y, w.z});
    }
    im.attach_triangles(std::move(world), m.indices.data(), m.triangle_count(),
                        GeometryRole{GeometryRole::mesh, static_cast<std::uint32_t>(i)});
  }
  const long long before = im.bytes.load();
  const double t0 = clock_ms();
  rtcCommitScene(im.scene);
  im.commit_ms = clock_ms() - t0;
  im.build_bytes = static_cast<std::size_t>(std::max(0LL, im.bytes.load() - before));
}

EmbreeTracer::~EmbreeTracer() {
  if (impl_->scene != nullptr) rtcReleaseScene(impl_->scene);
  if (impl_->device != nullptr) rtcReleaseDevice(impl_->device);
}

double EmbreeTracer::commit_ms() const { return impl_->commit_ms; }
std::size_t EmbreeTracer::build_bytes() const { return impl_->build_bytes; }
std::size_t EmbreeTracer::triangles() const { return impl_->triangles; }
bool EmbreeTracer::native16() const {
  return rtcGetDeviceProperty(impl_->device, RTC_DEVICE_PROPERTY_NATIVE_RAY16_SUPPORTED) != 0;
}

void EmbreeTracer::trace1(const RaySet& rays, TraceAnswers& out) const {
  const Impl& im = *impl_;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  for (std::size_t i = 0; i < rays.nearest.size(); ++i) {
    const TraceRay& r = rays.nearest[i];
    float t = r.t_max;
    std::uint32_t object = kMissed;
    std::uint32_t primitive = 0;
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
      im.resolve(rh.hit.geomID, rh.hit.primID, object, primitive);
    }
    out.object[i] = object;
    out.primitive[i] = primitive;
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

namespace {

// N consecutive rays of a kind a packet (the recorder ordered them by depth
// or light, so neighbours are coherent).
template <int N>
void trace_packets(const EmbreeTracer::Impl& im, const RaySet& rays, TraceAnswers& out) {
  using P = Packet<N>;
  RTCIntersectContext ctx;
  rtcInitIntersectContext(&ctx);
  ctx.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  alignas(64) int valid[N];
  alignas(64) typename P::RayHit rh;
  std::uint32_t plane_object[N];
  const std::size_t nn = rays.nearest.size();
  for (std::size_t base = 0; base < nn; base += N) {
    const int lanes = static_cast<int>(std::min<std::size_t>(N, nn - base));
    for (int k = 0; k < N; ++k) {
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
    P::intersect(valid, im.scene, &ctx, &rh);
    for (int k = 0; k < lanes; ++k) {
      std::uint32_t object = plane_object[k];
      std::uint32_t primitive = 0;
      if (rh.hit.geomID[k] != RTC_INVALID_GEOMETRY_ID) im.resolve(rh.hit.geomID[k], rh.hit.primID[k], object, primitive);
      out.object[base + k] = object;
      out.primitive[base + k] = primitive;
      out.t[base + k] = object == kMissed ? 0.0f : rh.ray.tfar[k];
    }
  }
  alignas(64) typename P::Ray ray;
  const std::size_t ns = rays.shadow.size();
  for (std::size_t base = 0; base < ns; base += N) {
    const int lanes = static_cast<int>(std::min<std::size_t>(N, ns - base));
    int live = 0;
    for (int k = 0; k < N; ++k) {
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
    P::occluded(valid, im.scene, &ctx, &ray);
    for (int k = 0; k < lanes; ++k) {
      if (valid[k] != 0) out.blocked[base + k] = ray.tfar[k] < 0.0f ? 1 : 0;
    }
  }
}

}  // namespace

void EmbreeTracer::trace8(const RaySet& rays, TraceAnswers& out) const { trace_packets<8>(*impl_, rays, out); }
void EmbreeTracer::trace16(const RaySet& rays, TraceAnswers& out) const { trace_packets<16>(*impl_, rays, out); }

}  // namespace rt::bench
