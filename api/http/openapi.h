#pragma once
// The service's self-description: the OpenAPI 3.1 document of every route in
// kRoutes, and the JSON Schema (draft 2020-12) of the JSON scene encoding.

#include <nlohmann/json.hpp>

namespace rt::api {

[[nodiscard]] const nlohmann::json& openapi_document();
[[nodiscard]] const nlohmann::json& scene_json_schema();

}  // namespace rt::api
