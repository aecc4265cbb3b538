# Scene codecs (course text, JSON) and their schema/OpenAPI description.
add_library(rt_scene_codecs STATIC
  codecs/gltf/gltf_load.cpp
  codecs/gltf/gltf_schema.cpp
  codecs/gltf/gltf_scene.cpp
  codecs/nearest_name.cpp
  http/openapi.cpp
  grading/random_scene.cpp
  codecs/scene_codec.cpp
  codecs/scene_json.cpp
  codecs/scene_json_stream.cpp
  codecs/scene_text.cpp
)
target_link_libraries(rt_scene_codecs
  PUBLIC rt_core nlohmann_json::nlohmann_json
  PRIVATE rt_warnings)
# The documents themselves are data (schemas/openapi.json, schemas/scene.schema.json);
# http/openapi.cpp only fills in the renderer version and the default limits.
rt_embed_text(rt_scene_codecs HEADER api/schemas/openapi_documents.h NAMESPACE rt::api::documents FILES
  schemas/openapi.json
  schemas/scene.schema.json
)

find_package(OpenSSL REQUIRED)

# The HTTP API: routes, problem details, job status JSON, metrics.
add_library(rt_api STATIC
  http/http_api.cpp
  codecs/base64.cpp
  grading/grading.cpp
  grading/grading_service.cpp
  http/job_json.cpp
  http/metrics.cpp
  http/problem.cpp
  http/problem_types.cpp
)
target_link_libraries(rt_api
  PUBLIC rt_scene_codecs rt_core nlohmann_json::nlohmann_json PkgConfig::HTTPLIB
  PRIVATE rt_warnings OpenSSL::Crypto)
