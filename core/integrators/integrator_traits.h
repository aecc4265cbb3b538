#pragma once
// The one table of facts about each integrator: its name, whether it is
// Monte Carlo, the tone map of its images and which parts of a Scene it
// reads. Code outside core/integrators/ asks these traits rather than
// comparing Integrator values; a new integrator is one more row here (and
// one more case in integrator_registry.cpp's dispatch).

#include <array>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "core/scene/scene.h"

namespace rt {

// How linear radiance becomes an 8-bit channel (core/image/image.h).
enum class ToneMap : std::uint8_t {
  aces_gamma,  // ACES (lecture 2's rational fit, clamped) -> gamma 1/2.2 -> round(255 v)
  clamp,       // round(255 clamp(v)), no tone mapping, no gamma
};

struct IntegratorTraits {
  Integrator integrator;
  std::string_view name;  // status JSON, logs, the CLI, the codecs, the Redis records, the OpenAPI enums
  // Monte Carlo: a pixel's value is a mean of random samples, so its image
  // has a variance and is graded against the reference's noise.
  bool noisy;
  ToneMap tone_map;
  bool ray_depth;  // Scene::ray_depth bounds its bounces (without it: one nearest hit a sample)
  bool lights;     // Scene::lights (directional and point lights) light it
  bool ambient;    // Scene::ambient is added at each diffuse hit
  bool emission;   // Object::emission lights it (emitting objects are its lights)
};

inline constexpr std::array<IntegratorTraits, 3> kIntegratorTraits{{
    {Integrator::whitted, "whitted", false, ToneMap::aces_gamma, true, true, true, false},
    {Integrator::flat, "flat", false, ToneMap::clamp, false, false, false, false},
    {Integrator::path, "path", true, ToneMap::aces_gamma, true, false, false, true},
}};

[[nodiscard]] constexpr const IntegratorTraits& traits(Integrator i) {
  for (const IntegratorTraits& t : kIntegratorTraits) {
    if (t.integrator == i) return t;
  }
  return kIntegratorTraits[0];  // unreachable: every enumerator has a row (checked below)
}

namespace integrator_traits_detail {
constexpr bool rows_in_enum_order() {
  for (std::size_t k = 0; k < kIntegratorTraits.size(); ++k) {
    if (static_cast<std::size_t>(kIntegratorTraits[k].integrator) != k) return false;
  }
  return true;
}
}  // namespace integrator_traits_detail
static_assert(integrator_traits_detail::rows_in_enum_order(), "one row per Integrator, in enum order");
static_assert(static_cast<std::size_t>(Integrator::path) + 1 == kIntegratorTraits.size(),
              "every Integrator has a row");

}  // namespace rt
