#pragma once
// The one place integrators are named: status JSON, logs, the CLI, the
// codecs and the Redis records all go through these two functions.

#include <optional>
#include <string_view>

#include "core/scene/scene.h"

namespace rt {

[[nodiscard]] constexpr std::string_view integrator_name(Integrator i) {
  switch (i) {
    case Integrator::whitted: return "whitted";
    case Integrator::flat: return "flat";
    case Integrator::path: return "path";
  }
  return "whitted";  // unreachable: every enumerator is named above
}

[[nodiscard]] constexpr std::optional<Integrator> integrator_from_name(std::string_view name) {
  for (Integrator i : {Integrator::whitted, Integrator::flat, Integrator::path}) {
    if (integrator_name(i) == name) return i;
  }
  return std::nullopt;
}

}  // namespace rt
