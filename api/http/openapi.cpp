#include "api/http/openapi.h"

#include <string>
#include <string_view>

#include "api/schemas/openapi_documents.h"
#include "core/integrators/integrator_traits.h"
#include "core/scene/limits.h"
#include "core/version.h"

namespace rt::api {

using nlohmann::json;

namespace {

// The documents are data, compiled in (api/CMakeLists.txt):
// - scene.schema.json: the JSON scene encoding (SCENE.md §1 and §4), exactly as
//   decode_json_scene reads it: every key it knows, which are required, their
//   types, ranges and defaults. Numbers are read as 32-bit floats, so every
//   number must be finite and within float range, and "zero" means zero as a
//   float: |x| <= 2^-150 rounds to 0, so the zero-length and greater-than-0
//   checks use that bound. The server's configurable size and count limits
//   (over them is 413, not 400) are described (below), not enforced.
// - openapi.json: the HTTP contract of API.md, one path per route, what routes
//   share as components; components/schemas/Scene is the scene schema, put in
//   below. Every route that reads or writes jobs lists 503 StoreUnavailable
//   (api::ServiceUnavailable: the shared job store cannot be reached).

// $refs of the standalone scene schema point into its own $defs; inside the
// OpenAPI document the same schema sits at components/schemas/Scene.
void rebase_refs(json& j, std::string_view from, const std::string& to) {
  if (j.is_object()) {
    for (auto& [k, v] : j.items()) {
      if (k == "$ref" && v.is_string()) {
        const std::string& ref = v.get_ref<const std::string&>();
        if (ref.starts_with(from)) v = to + ref.substr(from.size());
      } else {
        rebase_refs(v, from, to);
      }
    }
  } else if (j.is_array()) {
    for (auto& v : j) rebase_refs(v, from, to);
  }
}

// The integrator names, in the traits table's order: every integrator enum of
// both documents is this list.
json integrator_names() {
  json names = json::array();
  for (const IntegratorTraits& t : kIntegratorTraits) names.push_back(std::string(t.name));
  return names;
}

void append_description(json& schema, const std::string& more) {
  schema["description"] = schema.value("description", std::string()) + " " + more;
}

json build_scene_schema() {
  json s = json::parse(documents::kSceneSchema);
  // The server's limits are configurable (over them is 413, not 400): say the
  // defaults, do not enforce them in the schema.
  const SceneLimits limits;
  auto& p = s["properties"];
  p["integrator"]["enum"] = integrator_names();
  append_description(p["width"], "Server limit (413 over it, configurable): " + std::to_string(limits.max_width) +
                                     " by default, and width × height at most " +
                                     std::to_string(limits.max_pixels) + ".");
  append_description(p["height"], "Server limit (413 over it, configurable): " + std::to_string(limits.max_height) +
                                      " by default, and width × height at most " +
                                      std::to_string(limits.max_pixels) + ".");
  append_description(p["ray_depth"], "Server limit (413 over it, configurable): " +
                                         std::to_string(limits.max_ray_depth) + " by default.");
  append_description(p["samples"], "Server limit (413 over it, configurable): " +
                                       std::to_string(limits.max_samples) + " by default.");
  append_description(p["lights"], "Server limit (413 over it, configurable): " + std::to_string(limits.max_lights) +
                                      " lights by default.");
  append_description(p["objects"], "Server limits (413 over them, configurable): " +
                                       std::to_string(limits.max_objects) +
                                       " objects by default (planes, ellipsoids, boxes and mesh objects), and " +
                                       std::to_string(limits.max_triangles) +
                                       " triangles in all (triangle objects, plus every mesh's triangles once for "
                                       "each object placing it).");
  append_description(p["meshes"], "Server limits (413 over them, configurable): at most as many meshes as objects (" +
                                      std::to_string(limits.max_objects) + " by default); their triangles count "
                                      "against the triangle limit (" + std::to_string(limits.max_triangles) +
                                      " by default) once for each object placing them.");
  return s;
}

json build_openapi() {
  json doc = json::parse(documents::kOpenapi);
  json scene = scene_json_schema();
  scene.erase("$schema");
  scene.erase("$id");
  rebase_refs(scene, "#/$defs/", "#/components/schemas/Scene/$defs/");
  doc["components"]["schemas"]["Scene"] = std::move(scene);
  doc["components"]["schemas"]["JobStatus"]["properties"]["integrator"]["enum"] = integrator_names();
  doc["components"]["parameters"]["Integrator"]["schema"]["enum"] = integrator_names();
  doc["info"]["x-renderer-version"] = kRendererVersion;
  return doc;
}

}  // namespace

const json& scene_json_schema() {
  static const json schema = build_scene_schema();
  return schema;
}

const json& openapi_document() {
  static const json doc = build_openapi();
  return doc;
}

}  // namespace rt::api
