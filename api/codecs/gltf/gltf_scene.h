#pragma once
// glTF 2.0 (.gltf JSON or .glb) into the scene model, as SCENE.md §6 maps it.
// The image size and render settings come from DecodeOptions::overrides
// (width and height required); buffer URIs resolve only in
// DecodeOptions::resource_dir, and without one no file is ever opened.

#include <string_view>

#include "api/codecs/gltf/gltf_load.h"
#include "api/codecs/scene_decode.h"

namespace rt::api {

[[nodiscard]] SceneDecode decode_gltf_scene(std::string_view bytes, const DecodeOptions& options = {},
                                            GltfFileLog* log = nullptr);

}  // namespace rt::api
