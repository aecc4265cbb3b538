# Scene codecs (course text, JSON), and the HTTP-facing pieces of the service.
add_library(rt_scene_codecs STATIC
  scene_codec.cpp
  scene_json.cpp
  scene_text.cpp
)
target_link_libraries(rt_scene_codecs
  PUBLIC rt_core nlohmann_json::nlohmann_json
  PRIVATE rt_warnings)
