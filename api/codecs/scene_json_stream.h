#pragma once
// One streaming pass over a JSON scene (SCENE.md §4, §5). The elements of
// the top-level "objects" and "meshes" arrays are handed to a sink one at a
// time as they close, then dropped, so the document held at once is the
// scene's small top level plus one element; and the numeric arrays of a mesh
// ("positions", "normals", "indices") never become JSON values at all: they
// are read straight into float and uint32 vectors (a 1M-triangle mesh is 4.5M
// numbers: 72 MB as nlohmann values, 18 MB as these). Everything else is
// parsed into an ordinary nlohmann::json for the decoder's key checks.
//
// Bounds, so that nothing is allocated that a scene within its limits would
// not have: elements of "objects" (max_objects + max_triangles), of "meshes"
// (max_objects), mesh numbers in all (3 indices and 9 coordinates a triangle
// of max_triangles, for each of the three arrays), and values outside the
// captured arrays (a fixed number an element, and the lights' share for the
// top level). Past one the pass stops with an over-limit error.

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/codecs/scene_decode.h"
#include "core/scene/limits.h"

namespace rt::api {

// The mesh arrays of one element, each read as it streams by.
struct MeshArrays {
  bool has_positions = false, has_normals = false, has_indices = false;
  std::vector<float> positions;        // flat: x0 y0 z0 x1 ...
  std::vector<float> normals;          // flat, as positions
  std::vector<std::uint32_t> indices;  // 3 a triangle
  // Elements that are not what the array holds (not a number, not a float,
  // not an index), at their JSON Pointers; at most a few an array.
  std::vector<SceneIssue> errors;
};

enum class StreamSection { objects, meshes };

class SceneJsonSink {
 public:
  virtual ~SceneJsonSink() = default;
  // An element of "objects" or "meshes" at `index`, its mesh arrays taken
  // out (in `value` those keys hold an empty binary value as a marker).
  // Returning false stops the pass (the sink has recorded why).
  virtual bool element(StreamSection section, std::size_t index, nlohmann::json& value, MeshArrays& arrays) = 0;
  // The key appeared again: as in a JSON object, the later value wins, so
  // the elements handed over so far are to be forgotten.
  virtual void restart(StreamSection section) = 0;
};

struct SceneJsonStream {
  nlohmann::json root;  // the document; "objects" and "meshes" hold empty arrays when streamed
  std::optional<SceneIssue> error;  // invalid JSON, a number beyond double range, or a bound
  bool over_limit = false;           // the error is a bound (HTTP 413)
  bool stopped = false;              // the sink stopped the pass
};

[[nodiscard]] SceneJsonStream stream_scene_json(std::string_view text, const SceneLimits& limits, SceneJsonSink& sink);

// RFC 6901 escaping of one reference token.
[[nodiscard]] std::string escape_pointer_token(std::string_view k);

}  // namespace rt::api
