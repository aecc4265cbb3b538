#pragma once
// One entry point for both scene encodings.

#include <string_view>

#include "api/scene_decode.h"

namespace rt::api {

enum class SceneEncoding { text, json };

// JSON when the first non-blank byte is '{', the course text format otherwise.
[[nodiscard]] SceneEncoding sniff_encoding(std::string_view body);

[[nodiscard]] SceneDecode decode_scene(std::string_view body, SceneEncoding encoding,
                                       const DecodeOptions& options = {});

}  // namespace rt::api
