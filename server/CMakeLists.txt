add_executable(rt-render rt_render.cpp)
target_link_libraries(rt-render PRIVATE rt_scene_codecs rt_core rt_warnings)

add_executable(rt-compare rt_compare.cpp)
target_link_libraries(rt-compare PRIVATE rt_core rt_warnings)

# The shared queue (--redis) talks to Redis through hiredis.
pkg_check_modules(HIREDIS REQUIRED IMPORTED_TARGET hiredis)

add_library(rt_server_lib STATIC
  config.cpp
  http_server.cpp
  local_job_service.cpp
  preview_image.cpp
  preview_maker.cpp
  log.cpp
  redis_client.cpp
  redis_job_service.cpp
)
target_link_libraries(rt_server_lib
  PUBLIC rt_api rt_core nlohmann_json::nlohmann_json
  PRIVATE rt_warnings PkgConfig::HIREDIS)
target_compile_definitions(rt_server_lib PRIVATE RT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

add_executable(rt-server rt_server.cpp)
target_link_libraries(rt-server PRIVATE rt_server_lib rt_api PkgConfig::HTTPLIB rt_warnings)
