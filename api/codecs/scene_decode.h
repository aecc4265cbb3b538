#pragma once
// What the scene codecs return: a scene, or the errors that name where the
// input is wrong; warnings for what lenient reading skipped.

#include <optional>
#include <string>
#include <vector>

#include "api/codecs/scene_overrides.h"
#include "core/scene/limits.h"
#include "core/scene/scene.h"

namespace rt::api {

struct SceneIssue {
  int line = 0;          // text scenes: 1-based line; 0 for JSON and for scene_wide
  std::string pointer;   // JSON scenes: RFC 6901 pointer of the value
  std::string message;
  // Text scenes: about the scene as a whole (a command it lacks), no line to
  // point at. Such an issue has neither a line nor a pointer.
  bool scene_wide = false;
};

struct DecodeOptions {
  bool strict = false;  // text: unknown commands and extra arguments are errors, not warnings
  SceneLimits limits;
  // The image size and render settings a glTF lacks (the other encodings: overrides).
  SceneOverrides overrides;
  // glTF: the directory a .gltf's relative buffer URIs are read from (the CLI
  // passes the scene file's). Unset (HTTP): only data: URIs and a GLB's own
  // BIN chunk are read, and no file is ever opened.
  std::optional<std::string> resource_dir;
};

struct SceneDecode {
  std::optional<Scene> scene;          // set when errors is empty
  std::vector<SceneIssue> errors;
  std::vector<SceneIssue> warnings;
  bool over_limit = false;             // an error is a size/count limit (HTTP 413, not 400)

  [[nodiscard]] bool ok() const { return scene.has_value(); }
};

// "line 12: ..." / "/objects/3/radii: ..." / the bare message of a
// scene-wide issue, for logs and the CLI.
[[nodiscard]] std::string describe(const SceneIssue& issue);

}  // namespace rt::api
