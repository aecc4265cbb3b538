# Scene codecs (course text, JSON) and their schema/OpenAPI description.
add_library(rt_scene_codecs STATIC
  gltf_load.cpp
  gltf_schema.cpp
  gltf_scene.cpp
  nearest_name.cpp
  openapi.cpp
  random_scene.cpp
  scene_codec.cpp
  scene_json.cpp
  scene_json_stream.cpp
  scene_text.cpp
)
target_link_libraries(rt_scene_codecs
  PUBLIC rt_core nlohmann_json::nlohmann_json
  PRIVATE rt_warnings)
# The documents themselves are data (openapi.json, scene.schema.json);
# openapi.cpp only fills in the renderer version and the default limits.
rt_embed_text(rt_scene_codecs HEADER api/openapi_documents.h NAMESPACE rt::api::documents FILES
  openapi.json
  scene.schema.json
)

find_package(OpenSSL REQUIRED)

# The HTTP API: routes, problem details, job status JSON, metrics.
add_library(rt_api STATIC
  http_api.cpp
  base64.cpp
  grading.cpp
  grading_service.cpp
  job_json.cpp
  metrics.cpp
  problem.cpp
  problem_types.cpp
)
target_link_libraries(rt_api
  PUBLIC rt_scene_codecs rt_core nlohmann_json::nlohmann_json PkgConfig::HTTPLIB
  PRIVATE rt_warnings OpenSSL::Crypto)
