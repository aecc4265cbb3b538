#pragma once
// The material seam: what every integrator asks of a surface's scattering
// (pbrt-v4's BxDF: f, Sample_f, PDF). A hit and its object give a Bsdf
// (make_bsdf); the integrators ask it
//   f(wi)            the BSDF value for light arriving along wi (per steradian),
//   pdf(wi)          the density its own sampling gives wi (solid angle),
//   sample(d, u)     a direction with its weight f |cos| / pdf (delta lobes:
//                    their weight, the choice's probability divided out),
//   weight(wi, pdf)  f |cos| / pdf for a direction drawn from another density
//                    (the path integrator's light/BSDF mixture),
// and, for the Whitted integrator's deterministic split, the parameters of
// the delta lobes (media indices, the transmission tint), which
// core/materials/specular_lanes.h turns into rays four hits at a time.
//
// Directions: `d` is the incoming ray's unit direction (towards the
// surface), `wi` a unit direction away from it; the shading normal `n` faces
// the incoming ray (Hit::shading).
//
// Dispatch: a Bsdf is a small value (a kind and its parameters), built per
// hit on the stack; each query is one switch on `kind_`, inlined into the
// integrator's loop. No virtual call: the integrators query it once or
// twice per hit in their inner loops, and the Whitted integrator's lanes
// need the parameters as plain data anyway.
//
// A new material plugs in here: a BsdfKind, its cases in f, pdf, sample
// and weight (and is_delta), and its mapping from the scene's Material in
// make_bsdf. Every case computes in the order the integrators did before
// the seam existed, so renders keep their bytes (scripts/render_identity.sh).

#include <cmath>
#include <cstdint>
#include <numbers>

#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "core/geometry/hit.h"
#include "core/materials/optics.h"
#include "core/sampling/cosine_sampling.h"
#include "core/scene/scene.h"

namespace rt {

enum class BsdfKind : std::uint8_t {
  lambert,            // diffuse: f = albedo / pi, cosine-weighted sampling
  mirror,             // the course's metal: a perfect mirror tinted by its colour
  course_dielectric,  // the course's glass: Snell refraction, Schlick reflectance, tinted when entering
};

struct BsdfSample {
  glm::vec3 wi{0.0f};      // unit direction away from the surface
  glm::vec3 weight{0.0f};  // f |cos| / pdf; for a delta lobe its weight with the choice divided out
  float pdf = 0.0f;        // solid-angle density of wi; 0 for a delta lobe
  bool delta = false;      // a specular lobe: no density, not light-sampled, not in MIS
  bool transmitted = false;
};

// The surface interaction a material reads (pbrt's SurfaceInteraction):
// where, the geometric normal (inside/outside and ray offsets), the shading
// normal (lighting), which side the ray came from, and the surface
// coordinates (a triangle's barycentrics today; texture coordinates once
// meshes carry them).
struct SurfaceInteraction {
  glm::vec3 point{0.0f};
  glm::vec3 geometric{0.0f};  // unit, facing the incoming ray
  glm::vec3 shading{0.0f};    // unit, the same side as `geometric`
  glm::vec2 uv{0.0f};
  bool inside = false;
};

[[nodiscard]] inline SurfaceInteraction surface_interaction(const Hit& hit) {
  return {hit.point, hit.normal, hit.shading, hit.barycentric, hit.inside};
}

class Bsdf {
 public:
  [[nodiscard]] static Bsdf lambert(const glm::vec3& albedo, const glm::vec3& n) {
    return Bsdf(BsdfKind::lambert, albedo, n, 1.0f, 1.0f, false);
  }
  [[nodiscard]] static Bsdf mirror(const glm::vec3& tint, const glm::vec3& n) {
    return Bsdf(BsdfKind::mirror, tint, n, 1.0f, 1.0f, false);
  }
  // eta1: the index of the side the ray arrives from, eta2 the other's;
  // `tint_transmitted`: the refracted ray enters the glass and takes its colour.
  [[nodiscard]] static Bsdf course_dielectric(const glm::vec3& tint, const glm::vec3& n, float eta1, float eta2,
                                              bool tint_transmitted) {
    return Bsdf(BsdfKind::course_dielectric, tint, n, eta1, eta2, tint_transmitted);
  }

  // A Bsdf views its colour and normal: temporaries would dangle.
  static Bsdf lambert(const glm::vec3&&, const glm::vec3&) = delete;
  static Bsdf lambert(const glm::vec3&, const glm::vec3&&) = delete;
  static Bsdf mirror(const glm::vec3&&, const glm::vec3&) = delete;
  static Bsdf mirror(const glm::vec3&, const glm::vec3&&) = delete;
  static Bsdf course_dielectric(const glm::vec3&&, const glm::vec3&, float, float, bool) = delete;
  static Bsdf course_dielectric(const glm::vec3&, const glm::vec3&&, float, float, bool) = delete;

  [[nodiscard]] BsdfKind kind() const { return kind_; }
  [[nodiscard]] bool is_delta() const { return kind_ != BsdfKind::lambert; }
  // lambert: the albedo; mirror: its tint; dielectric: the transmission tint.
  [[nodiscard]] const glm::vec3& color() const { return *color_; }
  [[nodiscard]] const glm::vec3& normal() const { return *n_; }
  // The media indices (1, 1 for anything but a dielectric).
  [[nodiscard]] float eta1() const { return eta1_; }
  [[nodiscard]] float eta2() const { return eta2_; }
  [[nodiscard]] bool tints_transmission() const { return tint_; }

  [[nodiscard]] glm::vec3 f(const glm::vec3& wi) const {
    if (kind_ != BsdfKind::lambert || !(glm::dot(wi, *n_) > 0.0f)) return glm::vec3(0.0f);  // delta: 0 off its lobe
    return *color_ * std::numbers::inv_pi_v<float>;
  }

  [[nodiscard]] float pdf(const glm::vec3& wi) const { return pdf_at_cos(glm::dot(wi, *n_)); }
  // pdf() given cos_wi = dot(wi, normal()), which a caller that culled by it has already.
  [[nodiscard]] float pdf_at_cos(float cos_wi) const {
    if (kind_ != BsdfKind::lambert) return 0.0f;
    return cos_wi * std::numbers::inv_pi_v<float>;  // the cosine lobe (negative below: callers cull first)
  }

  // f |cos| / pdf_used for a non-delta lobe and a direction wi above the
  // surface drawn with density pdf_used: (cos / pi) / pdf_used times the
  // albedo, in that order (the order the path integrator's mixture used).
  [[nodiscard]] glm::vec3 weight(const glm::vec3& wi, float pdf_used) const {
    return weight_at_cos(glm::dot(wi, *n_), pdf_used);
  }
  [[nodiscard]] glm::vec3 weight_at_cos(float cos_wi, float pdf_used) const {
    return *color_ * (cos_wi * std::numbers::inv_pi_v<float> / pdf_used);
  }

  // d: the incoming ray's direction; u_lobe picks a delta lobe (the
  // dielectric's reflection with probability R), u the direction of a
  // non-delta lobe (two uniforms in [0, 1)).
  // Always inlined: at a call site that has tested is_delta() the switch
  // folds to the one case, and what the caller does not read (a pdf, a
  // weight) is not computed (without it: +8 % of practice3_3's
  // instructions under callgrind).
  [[nodiscard, gnu::always_inline]] BsdfSample sample(const glm::vec3& d, float u_lobe, const glm::vec2& u) const {
    BsdfSample s;
    switch (kind_) {
      case BsdfKind::lambert:
        s.wi = cosine_direction(*n_, u.x, u.y);
        s.weight = *color_ * 1.0f;  // (albedo / pi) cos / (cos / pi)
        s.pdf = cosine_pdf(*n_, s.wi);
        return s;
      case BsdfKind::mirror:
        s.wi = optics::reflect(d, *n_);
        s.weight = *color_;
        s.delta = true;
        return s;
      case BsdfKind::course_dielectric: {
        // One of the two rays, reflection with probability R: the estimator
        // R L_r / R + (1 - R) L_t / (1 - R) keeps the mean of Whitted's sum.
        s.delta = true;
        const optics::Refraction refr = optics::refract(d, *n_, eta1_ / eta2_);
        if (refr.total_internal || u_lobe < optics::schlick(refr.cos_theta1, eta1_, eta2_)) {
          s.wi = optics::reflect(d, *n_);
          s.weight = glm::vec3(1.0f);
        } else {
          s.wi = refr.direction;
          s.weight = tint_ ? *color_ : glm::vec3(1.0f);
          s.transmitted = true;
        }
        return s;
      }
    }
    return s;
  }

 private:
  Bsdf(BsdfKind kind, const glm::vec3& color, const glm::vec3& n, float eta1, float eta2, bool tint)
      : color_(&color), n_(&n), eta1_(eta1), eta2_(eta2), kind_(kind), tint_(tint) {}

  // A view of the object's colour and the hit's shading normal, not copies
  // (copying them cost the path integrator ~3 % of its instructions): a Bsdf
  // is valid while what it was made from is, which in the integrators is
  // the hit it is asked about.
  const glm::vec3* color_;
  const glm::vec3* n_;  // the shading normal, facing the incoming ray
  float eta1_, eta2_;
  BsdfKind kind_;
  bool tint_;
};

// The scene's material model (SCENE.md §1, §8) mapped onto the seam: the
// course's three materials at a hit (lighting and scattering by the shading
// normal; a dielectric's media by which side the ray came from). The Bsdf
// views `obj`'s colour and `shading`: both must outlive it.
[[nodiscard]] inline Bsdf make_bsdf(const Object& obj, const glm::vec3& shading, bool inside) {
  switch (obj.material) {
    case Material::metallic: return Bsdf::mirror(obj.color, shading);
    case Material::dielectric:
      return Bsdf::course_dielectric(obj.color, shading, inside ? obj.ior : 1.0f, inside ? 1.0f : obj.ior, !inside);
    case Material::diffuse: break;
  }
  return Bsdf::lambert(obj.color, shading);
}

Bsdf make_bsdf(const Object&, const glm::vec3&&, bool) = delete;  // the Bsdf would view a temporary

[[nodiscard]] inline Bsdf make_bsdf(const Object& obj, const SurfaceInteraction& si) {
  return make_bsdf(obj, si.shading, si.inside);
}

Bsdf make_bsdf(const Object&, const SurfaceInteraction&&) = delete;
Bsdf make_bsdf(const Object&, const Hit&&) = delete;

[[nodiscard]] inline Bsdf make_bsdf(const Object& obj, const Hit& hit) {
  return make_bsdf(obj, hit.shading, hit.inside);
}

}  // namespace rt
