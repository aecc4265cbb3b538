#pragma once
// The course's line-based scene format (SCENE.md §3).

#include <string>
#include <string_view>

#include "api/codecs/scene_decode.h"

namespace rt::api {

[[nodiscard]] SceneDecode decode_text_scene(std::string_view text, const DecodeOptions& options = {});

// The scene in the course format, numbers in shortest round-trip form; reading
// it back gives the same Scene.
[[nodiscard]] std::string encode_text_scene(const Scene& scene);

}  // namespace rt::api
