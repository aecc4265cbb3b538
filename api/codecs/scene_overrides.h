#pragma once
// What a request or command line says about the render besides the scene
// (API.md: ?width=&height=&samples=&ray_depth=&integrator=, rt-render's
// flags). A glTF says none of it, so for a glTF these are the values (width
// and height required, the rest SCENE.md §1's defaults when unset); for the
// text and JSON encodings a value that is set replaces the scene's own.

#include <optional>

#include <glm/vec3.hpp>

#include "core/scene/scene.h"

namespace rt::api {

struct SceneOverrides {
  std::optional<int> width, height;  // pixels
  std::optional<int> samples;        // per pixel
  std::optional<int> ray_depth;      // rays on a path
  std::optional<glm::vec3> background, ambient;
  std::optional<Integrator> integrator;
};

}  // namespace rt::api
