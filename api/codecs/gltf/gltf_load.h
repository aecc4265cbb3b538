#pragma once
// glTF bytes (.gltf JSON or .glb) into tinygltf's Model, safely: the GLB
// container is checked chunk by chunk, every buffer URI is checked before
// anything reads it (SCENE.md §6: over HTTP only data: URIs and the GLB's own
// BIN chunk), and tinygltf's file system is ours. The mapping onto the scene
// model is api/codecs/gltf/gltf_scene.cpp.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "api/codecs/scene_decode.h"
#include "api/codecs/gltf/tiny_gltf_config.h"

namespace rt::api {

// What the loader asked of the file system (tests prove an upload opens nothing).
struct GltfFileLog {
  int lookups = 0;                   // existence checks of a path
  int opens = 0;                     // files opened for reading
  std::vector<std::string> refused;  // paths asked for outside the resource directory
};

struct GltfLoadOptions {
  std::optional<std::string> resource_dir;      // unset: no file is ever opened
  std::uint64_t max_file_bytes = 1ULL << 30;    // a .bin beside a .gltf, at most
  GltfFileLog* log = nullptr;
};

// "glTF" magic: a binary glTF (GLB).
[[nodiscard]] bool is_glb(std::string_view bytes);

// The model, or false with the errors (each naming its glTF JSON pointer
// where there is one) added to `errors`; what was skipped goes to `warnings`.
[[nodiscard]] bool load_gltf_model(std::string_view bytes, const GltfLoadOptions& options, tinygltf::Model& model,
                                   std::vector<SceneIssue>& errors, std::vector<SceneIssue>& warnings);

}  // namespace rt::api
