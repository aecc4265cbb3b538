#pragma once
// The one place integrators are named: status JSON, logs, the CLI, the
// codecs and the Redis records all go through these two functions, which
// read the names from the traits table (core/integrators/integrator_traits.h).

#include <optional>
#include <string_view>

#include "core/integrators/integrator_traits.h"
#include "core/scene/scene.h"

namespace rt {

[[nodiscard]] constexpr std::string_view integrator_name(Integrator i) { return traits(i).name; }

[[nodiscard]] constexpr std::optional<Integrator> integrator_from_name(std::string_view name) {
  for (const IntegratorTraits& t : kIntegratorTraits) {
    if (t.name == name) return t.integrator;
  }
  return std::nullopt;
}

}  // namespace rt
