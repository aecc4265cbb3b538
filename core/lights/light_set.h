#pragma once
// The light seam: every light of a scene behind one interface (pbrt-v4's
// Light: SampleLi, PDF_Li, Phi), which the Whitted and the path integrator
// both draw their lights through. Light i of a LightSet is
//   [0, P)          the punctual lights (point, directional: delta lights,
//                   lit by next-event estimation only, never hit),
//   [P, P + A)      the area lights: every emitting box, ellipsoid and
//                   triangle, and the triangles of emitting meshes
//                   (core/lights/light_sampler.h; its limits apply),
//   P + A           the background, when it is not black (the radiance of
//                   every ray that escapes).
// For each: sample_li (a direction from a point with what arrives along
// it, its density and how far a shadow ray must stay clear), pdf_li (the
// density sample_li gives a direction) and power (its flux, for choosing
// lights by power).
//
// Besides the per-light queries, the two aggregate forms the integrators
// use today: the punctual lights as Whitted lights them (lecture 2:
// sample_light and its four-lane form, core/lights/light_sample*.h), and
// the path integrator's mixture over the area lights (a light chosen
// uniformly, then a point on it; LightSampler::sample / pdf).
//
// Dispatch: one switch on the light's kind per query, no virtual call (a
// light is queried per bounce in the integrators' inner loops).
//
// A new kind of light plugs in here: a LightKind, its cases in sample_li,
// pdf_li and power, and where its lights are collected in the constructor;
// an integrator that chooses among lights (issue 25: by power) reads only
// this interface.

#include <cstddef>
#include <cstdint>
#include <vector>

#include <glm/vec3.hpp>

#include "core/lights/light_sample.h"
#include "core/lights/light_sampler.h"
#include "core/scene/scene.h"

namespace rt {

enum class LightKind : std::uint8_t { directional, point, area, background };

struct LightLiSample {
  glm::vec3 wi{0.0f};     // unit, from the point towards the light
  // What arrives along wi: radiance (per steradian) from an area light or
  // the background; from a delta light the intensity it delivers there
  // (a point light's attenuated by c0 + c1 R + c2 R^2, lecture 2), to be
  // multiplied by the cosine and the BSDF without a density.
  glm::vec3 li{0.0f};
  float pdf = 0.0f;       // solid-angle density of wi; 1 for a delta light
  float distance = 0.0f;  // a shadow ray's length: to the light's point; +inf for a directional light or the background
  bool delta = false;
};

class LightSet {
 public:
  // `punctual`: the scene's point and directional lights with unit
  // directions (World::lights()), copied.
  LightSet(const Scene& scene, std::vector<Light> punctual);

  [[nodiscard]] std::size_t size() const { return punctual_.size() + area_.size() + (background_ ? 1 : 0); }
  [[nodiscard]] LightKind kind(std::size_t i) const;

  // u: three uniforms in [0, 1) (an area light's face and point; the background's direction).
  [[nodiscard]] LightLiSample sample_li(std::size_t i, const glm::vec3& x, const glm::vec3& u) const;
  // The density sample_li(i, x, .) gives the unit direction wi: 0 for a delta light.
  [[nodiscard]] float pdf_li(std::size_t i, const glm::vec3& x, const glm::vec3& wi) const;
  // Flux (radiant power, RGB). A point light: 4 pi I; an area light: pi Le
  // times its emitting area (both sides of a triangle); a directional
  // light and the background, which reach the whole scene: through a disc
  // of the scene's bounding radius (pi r^2 E, and pi r^2 times pi Le).
  [[nodiscard]] glm::vec3 power(std::size_t i) const;

  // The punctual lights as the Whitted integrator lights them (sample_light,
  // sample_light_lanes; lecture 2).
  [[nodiscard]] const std::vector<Light>& punctual() const { return punctual_; }
  // The path integrator's mixture over the area lights (uniform choice,
  // then a point on the light) and its density.
  [[nodiscard]] const LightSampler& area() const { return area_; }

 private:
  std::vector<Light> punctual_;
  LightSampler area_;
  glm::vec3 background_color_{0.0f};
  bool background_ = false;
  float scene_radius_ = 0.0f;  // of a sphere about the objects' centres holding their bounds (planes aside)
};

}  // namespace rt
