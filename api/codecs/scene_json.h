#pragma once
// The JSON scene encoding (SCENE.md §4).

#include <string>
#include <string_view>

#include <nlohmann/json_fwd.hpp>

#include "api/codecs/scene_decode.h"

namespace rt::api {

// Documents nested deeper than this are refused before they are parsed.
inline constexpr int kMaxJsonDepth = 64;

[[nodiscard]] SceneDecode decode_json_scene(std::string_view text, const DecodeOptions& options = {});

// The scene as JSON with every field explicit, numbers in shortest
// round-trip form. Dumped, it is the canonical form results are keyed by.
[[nodiscard]] nlohmann::json encode_json_scene(const Scene& scene);

}  // namespace rt::api
