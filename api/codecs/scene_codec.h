#pragma once
// One entry point for every scene encoding.

#include <string_view>

#include "api/codecs/scene_decode.h"

namespace rt::api {

enum class SceneEncoding { text, json, gltf };

// glTF when the body starts with the GLB magic "glTF"; JSON when the first
// non-blank byte is '{' (a .gltf is JSON too: tell it by its content type or
// file extension); the course text format otherwise.
[[nodiscard]] SceneEncoding sniff_encoding(std::string_view body);

// The encoding a file name's extension names (.txt, .json, .gltf, .glb), if any.
[[nodiscard]] std::optional<SceneEncoding> encoding_from_path(std::string_view path);

// DecodeOptions::overrides: a glTF's image size and settings; for text and
// JSON, each one set replaces the scene's own (checked against the limits).
[[nodiscard]] SceneDecode decode_scene(std::string_view body, SceneEncoding encoding,
                                       const DecodeOptions& options = {});

}  // namespace rt::api
