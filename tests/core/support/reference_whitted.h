#pragma once
// An independent Whitted renderer written from SCENE.md §1, §2 and §5 alone,
// for the tests that check the core against it: double precision, one ray a
// pixel through its centre, every ray tested against every object and every
// triangle (no World, no BVH, no packets, none of the core's shape code).
// Slow by design; meant for images of a few thousand pixels.
//
// Besides the radiance it gives each pixel's hit signature: a hash of the
// (object, primitive) of every ray of the pixel's ray tree and of every
// shadow verdict, in tree order. Two neighbouring pixels with different
// signatures sit on an edge of something the pixel sees (a silhouette, a
// triangle edge, a shadow boundary, any of those in a reflection), where a
// float renderer may rightly decide the other way.

#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>
#include <glm/vec3.hpp>

#include "core/scene/scene.h"

namespace rt::test {

class ReferenceWhitted {
 public:
  explicit ReferenceWhitted(const Scene& scene) : scene_(scene) {
    for (std::size_t i = 0; i < scene.objects.size(); ++i) prepare(static_cast<std::uint32_t>(i));
  }

  struct Pixel {
    glm::dvec3 radiance{0.0};
    std::uint64_t signature = 0;
    std::uint32_t object = kNone;  // the camera ray's hit (kNone: background)
    std::uint32_t primitive = 0;
  };
  static constexpr std::uint32_t kNone = 0xffffffffu;

  // SCENE.md §2's camera ray through the centre of pixel (px, py).
  [[nodiscard]] Pixel pixel(int px, int py) const {
    const Camera& c = scene_.camera;
    const double tan_x = std::tan(0.5 * static_cast<double>(c.fov_x));
    const double tan_y = tan_x * scene_.height / scene_.width;
    const double x = (2.0 * (px + 0.5) / scene_.width - 1.0) * tan_x;
    const double y = -(2.0 * (py + 0.5) / scene_.height - 1.0) * tan_y;
    const glm::dvec3 d =
        glm::normalize(x * glm::dvec3(c.right) + y * glm::dvec3(c.up) + glm::dvec3(c.forward));
    Pixel p;
    p.signature = 1469598103934665603ull;  // FNV-1a offset basis
    const std::optional<HitD> first = nearest(glm::dvec3(c.position), d);
    if (first) {
      p.object = first->object;
      p.primitive = first->primitive;
    }
    p.radiance = trace(glm::dvec3(c.position), d, 1, p.signature);
    return p;
  }

 private:
  static constexpr double kEpsilon = 1e-4;  // SCENE.md §2's offset of secondary rays
  static constexpr double kInf = std::numeric_limits<double>::infinity();

  struct Tri {
    glm::dvec3 a, b, c;
    glm::dvec3 na, nb, nc;  // world vertex normals; zero: flat
  };
  struct Prepared {
    glm::dquat q{1.0, 0.0, 0.0, 0.0};  // unit
    glm::dvec3 position{0.0};
    std::vector<Tri> triangles;  // triangle and mesh objects, world space
  };
  struct HitD {
    double t = kInf;
    std::uint32_t object = kNone;
    std::uint32_t primitive = 0;
    glm::dvec3 geometric{0.0};  // unit, facing the ray
    glm::dvec3 shading{0.0};    // unit, flipped with the geometric one
    bool inside = false;
  };

  void prepare(std::uint32_t i) {
    const Object& o = scene_.objects[i];
    Prepared p;
    p.q = glm::normalize(glm::dquat(o.rotation.w, o.rotation.x, o.rotation.y, o.rotation.z));
    p.position = glm::dvec3(o.position);
    if (o.shape == ShapeType::triangle) {
      p.triangles.push_back(Tri{to_world(p, glm::dvec3(o.vertices[0])), to_world(p, glm::dvec3(o.vertices[1])),
                                to_world(p, glm::dvec3(o.vertices[2])), {}, {}, {}});
    } else if (o.shape == ShapeType::mesh) {
      const Mesh& m = *scene_.meshes[o.mesh];
      const glm::dmat3 linear(o.linear);
      const glm::dmat3 normal_map = glm::mat3_cast(p.q) * glm::transpose(glm::inverse(linear));
      const auto world = [&](std::uint32_t k) { return to_world(p, linear * glm::dvec3(m.positions[k])); };
      const auto normal = [&](std::uint32_t k) {
        return m.normals.empty() ? glm::dvec3(0.0) : normal_map * glm::dvec3(m.normals[k]);
      };
      for (std::size_t t = 0; t < m.triangle_count(); ++t) {
        const std::uint32_t i0 = m.indices[3 * t], i1 = m.indices[3 * t + 1], i2 = m.indices[3 * t + 2];
        p.triangles.push_back(Tri{world(i0), world(i1), world(i2), normal(i0), normal(i1), normal(i2)});
      }
    }
    prepared_.push_back(std::move(p));
  }

  static glm::dvec3 to_world(const Prepared& p, const glm::dvec3& local) { return p.position + p.q * local; }

  // Nearest t > t_min of the analytic shape in object space (o, d), and its
  // outward object-space normal; t = inf for a miss.
  static double analytic(const Object& obj, const glm::dvec3& o, const glm::dvec3& d, double t_min,
                         glm::dvec3& n_out) {
    const glm::dvec3 s(obj.size);
    if (obj.shape == ShapeType::plane) {
      const double dn = glm::dot(d, s);
      if (dn == 0.0) return kInf;
      const double t = -glm::dot(o, s) / dn;
      n_out = s;
      return t > t_min ? t : kInf;
    }
    if (obj.shape == ShapeType::ellipsoid) {
      const glm::dvec3 os = o / s, ds = d / s;
      const double a = glm::dot(ds, ds), b = glm::dot(os, ds), c = glm::dot(os, os) - 1.0;
      const double disc = b * b - a * c;
      if (disc < 0.0) return kInf;
      const double root = std::sqrt(disc);
      for (const double t : {(-b - root) / a, (-b + root) / a}) {
        if (t > t_min) {
          n_out = (o + t * d) / (s * s);
          return t;
        }
      }
      return kInf;
    }
    // Box |x| <= s: the slabs.
    double t0 = -kInf, t1 = kInf;
    for (int k = 0; k < 3; ++k) {
      if (d[k] == 0.0) {
        if (std::fabs(o[k]) > s[k]) return kInf;
        continue;
      }
      double a = (-s[k] - o[k]) / d[k], b = (s[k] - o[k]) / d[k];
      if (a > b) std::swap(a, b);
      t0 = std::max(t0, a);
      t1 = std::min(t1, b);
    }
    if (t0 > t1) return kInf;
    const double t = t0 > t_min ? t0 : t1 > t_min ? t1 : kInf;
    if (t == kInf) return kInf;
    const glm::dvec3 q = (o + t * d) / s;
    int axis = 0;
    for (int k = 1; k < 3; ++k) {
      if (std::fabs(q[k]) > std::fabs(q[axis])) axis = k;
    }
    n_out = glm::dvec3(0.0);
    n_out[axis] = q[axis] > 0.0 ? 1.0 : -1.0;
    return t;
  }

  // Möller-Trumbore in double: t > t_min, barycentrics of B and C.
  static double triangle(const Tri& tr, const glm::dvec3& o, const glm::dvec3& d, double t_min, double& b1,
                         double& b2) {
    const glm::dvec3 e1 = tr.b - tr.a, e2 = tr.c - tr.a;
    const glm::dvec3 p = glm::cross(d, e2);
    const double det = glm::dot(e1, p);
    if (det == 0.0) return kInf;
    const glm::dvec3 s = o - tr.a;
    b1 = glm::dot(s, p) / det;
    if (b1 < 0.0 || b1 > 1.0) return kInf;
    const glm::dvec3 q = glm::cross(s, e1);
    b2 = glm::dot(d, q) / det;
    if (b2 < 0.0 || b1 + b2 > 1.0) return kInf;
    const double t = glm::dot(e2, q) / det;
    return t > t_min ? t : kInf;
  }

  // The nearest hit with t > 0; equal t goes to the lower (object, primitive).
  [[nodiscard]] std::optional<HitD> nearest(const glm::dvec3& o, const glm::dvec3& d) const {
    HitD best;
    glm::dvec3 n_best(0.0), shading_best(0.0);
    for (std::uint32_t i = 0; i < scene_.objects.size(); ++i) {
      const Object& obj = scene_.objects[i];
      const Prepared& p = prepared_[i];
      if (obj.shape == ShapeType::triangle || obj.shape == ShapeType::mesh) {
        for (std::uint32_t k = 0; k < p.triangles.size(); ++k) {
          const Tri& tr = p.triangles[k];
          double b1 = 0.0, b2 = 0.0;
          const double t = triangle(tr, o, d, 0.0, b1, b2);
          if (!(t < best.t)) continue;
          best.t = t;
          best.object = i;
          best.primitive = obj.shape == ShapeType::mesh ? k : 0;
          n_best = glm::cross(tr.b - tr.a, tr.c - tr.a);
          shading_best = (1.0 - b1 - b2) * tr.na + b1 * tr.nb + b2 * tr.nc;
        }
        continue;
      }
      const glm::dquat qc = glm::conjugate(p.q);
      glm::dvec3 n_local(0.0);
      const double t = analytic(obj, qc * (o - p.position), qc * d, 0.0, n_local);
      if (!(t < best.t)) continue;
      best.t = t;
      best.object = i;
      best.primitive = 0;
      n_best = p.q * n_local;
      shading_best = glm::dvec3(0.0);
    }
    if (best.object == kNone) return std::nullopt;
    best.geometric = glm::normalize(n_best);
    best.shading = shading_best == glm::dvec3(0.0) ? best.geometric : glm::normalize(shading_best);
    if (glm::dot(d, best.geometric) > 0.0) {
      best.geometric = -best.geometric;
      best.shading = -best.shading;
      best.inside = true;
    }
    return best;
  }

  // Anything with 0 < t < t_max.
  [[nodiscard]] bool occluded(const glm::dvec3& o, const glm::dvec3& d, double t_max) const {
    const std::optional<HitD> h = nearest(o, d);
    return h && h->t < t_max;
  }

  static void mix(std::uint64_t& h, std::uint64_t v) {
    for (int k = 0; k < 8; ++k) {
      h ^= (v >> (8 * k)) & 0xffu;
      h *= 1099511628211ull;  // FNV-1a prime
    }
  }

  glm::dvec3 trace(const glm::dvec3& o, const glm::dvec3& d, int depth, std::uint64_t& sig) const {
    if (depth > scene_.ray_depth) {
      mix(sig, 0xdeadull);
      return glm::dvec3(scene_.background);
    }
    const std::optional<HitD> hit = nearest(o, d);
    if (!hit) {
      mix(sig, 0xb9ull);
      return glm::dvec3(scene_.background);
    }
    mix(sig, (std::uint64_t{hit->object} << 32) | hit->primitive);
    const Object& obj = scene_.objects[hit->object];
    const glm::dvec3 p = o + hit->t * d;
    const glm::dvec3 color(obj.color);
    const glm::dvec3& n = hit->shading;
    if (obj.material == Material::diffuse) {
      glm::dvec3 sum(scene_.ambient);
      const glm::dvec3 shadow_origin = p + kEpsilon * hit->geometric;
      for (const Light& light : scene_.lights) {
        glm::dvec3 l, intensity(light.intensity);
        double t_max = kInf;
        if (light.type == LightType::directional) {
          l = glm::normalize(glm::dvec3(light.direction));
        } else {
          const glm::dvec3 to = glm::dvec3(light.position) - p;
          const double r = glm::length(to);
          l = to / r;
          t_max = r;
          const glm::dvec3 c(light.attenuation);
          intensity /= c.x + c.y * r + c.z * r * r;
        }
        const double cos_theta = glm::dot(l, n);
        if (cos_theta <= 0.0) continue;
        const bool blocked = occluded(shadow_origin, l, t_max);
        mix(sig, blocked ? 0x5bull : 0x5aull);
        if (!blocked) sum += intensity * cos_theta;
      }
      return color * sum;
    }
    const glm::dvec3 r = d - 2.0 * glm::dot(n, d) * n;
    if (obj.material == Material::metallic) return color * trace(p + kEpsilon * r, r, depth + 1, sig);
    const double eta1 = hit->inside ? obj.ior : 1.0, eta2 = hit->inside ? 1.0 : obj.ior;
    const double eta = eta1 / eta2;
    const double cos1 = -glm::dot(n, d);
    const double sin2 = eta * std::sqrt(std::max(0.0, 1.0 - cos1 * cos1));
    const glm::dvec3 reflected = trace(p + kEpsilon * r, r, depth + 1, sig);
    if (sin2 > 1.0) return reflected;
    const double cos2 = std::sqrt(1.0 - sin2 * sin2);
    const glm::dvec3 t = glm::normalize(eta * d + (eta * cos1 - cos2) * n);
    const double r0 = ((eta1 - eta2) / (eta1 + eta2)) * ((eta1 - eta2) / (eta1 + eta2));
    const double k = r0 + (1.0 - r0) * std::pow(1.0 - cos1, 5.0);
    glm::dvec3 refracted = trace(p + kEpsilon * t, t, depth + 1, sig);
    if (!hit->inside) refracted *= color;
    return k * reflected + (1.0 - k) * refracted;
  }

  const Scene& scene_;
  std::vector<Prepared> prepared_;
};

}  // namespace rt::test
