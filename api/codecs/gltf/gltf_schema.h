#pragma once
// The types of the glTF 2.0 properties the decoder reads (and of every
// "name" and "extensions" beside them), checked on the parsed document
// before tinygltf sees it: tinygltf reads a property of the wrong type as
// absent (a "scene": "hello" would silently become no default scene), and
// the glTF 2.0 schema says such a file is invalid. Each error names its
// JSON pointer.

#include <vector>

#include <nlohmann/json_fwd.hpp>

#include "api/codecs/scene_decode.h"

namespace rt::api {

void check_gltf_types(const nlohmann::json& doc, std::vector<SceneIssue>& errors);

}  // namespace rt::api
