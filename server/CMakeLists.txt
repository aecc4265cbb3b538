# server/ by concern: jobs/ (the JobService implementations), http/ (the HTTP
# server, rt-server's settings, its log), cli/ (one file per executable),
# web/ (the frontend, served from disk), examples/ (scenes the frontend offers).

add_executable(rt-render cli/rt_render.cpp)
target_link_libraries(rt-render PRIVATE rt_scene_codecs rt_core rt_warnings)

add_executable(rt-scene cli/rt_scene.cpp)
target_link_libraries(rt-scene PRIVATE rt_scene_codecs rt_warnings)

# Grades a course program as the bot does (random scenes, time limits).
add_executable(rt-grade cli/rt_grade.cpp cli/program_run.cpp)
target_link_libraries(rt-grade PRIVATE rt_api rt_scene_codecs rt_core PkgConfig::HTTPLIB nlohmann_json::nlohmann_json rt_warnings)

add_executable(rt-compare cli/rt_compare.cpp)
target_link_libraries(rt-compare PRIVATE rt_core rt_warnings)

# The shared queue (--redis) talks to Redis through hiredis.
pkg_check_modules(HIREDIS REQUIRED IMPORTED_TARGET hiredis)

add_library(rt_server_lib STATIC
  http/config.cpp
  http/http_server.cpp
  http/log.cpp
  jobs/local_job_service.cpp
  jobs/preview_image.cpp
  jobs/preview_maker.cpp
  jobs/redis_assembler.cpp
  jobs/redis_client.cpp
  jobs/redis_job_service.cpp
  jobs/redis_preview.cpp
  jobs/redis_recovery.cpp
  jobs/redis_tile_queue.cpp
  jobs/redis_tile_worker.cpp
)
target_link_libraries(rt_server_lib
  PUBLIC rt_api rt_core nlohmann_json::nlohmann_json
  PRIVATE rt_warnings PkgConfig::HIREDIS)
target_compile_definitions(rt_server_lib PRIVATE RT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
# The Redis job store's Lua scripts, compiled in as lua::kPrelude, lua::kSubmit, ...
rt_embed_text(rt_server_lib HEADER server/jobs/redis_lua.h NAMESPACE rt::server::lua FILES
  jobs/lua/prelude.lua
  jobs/lua/cancel.lua
  jobs/lua/evict.lua
  jobs/lua/fail.lua
  jobs/lua/finish.lua
  jobs/lua/release.lua
  jobs/lua/renew.lua
  jobs/lua/restore.lua
  jobs/lua/stats.lua
  jobs/lua/status.lua
  jobs/lua/submit.lua
  jobs/lua/tile_begin.lua
  jobs/lua/tile_done.lua
  jobs/lua/trim.lua
)

add_executable(rt-server cli/rt_server.cpp)
target_link_libraries(rt-server PRIVATE rt_server_lib rt_api PkgConfig::HTTPLIB rt_warnings)
