cmake_minimum_required(VERSION 3.25)
project(whitted_render_server VERSION 0.1.0 LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
set(CMAKE_RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/bin)

option(RT_NATIVE "Tune for the build machine's CPU (-march=native)" OFF)

# One place for warnings; every target links it PRIVATE.
add_library(rt_warnings INTERFACE)
target_compile_options(rt_warnings INTERFACE -Wall -Wextra -Wpedantic -Wshadow -Wconversion
                       -Wno-sign-conversion)

find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
pkg_check_modules(DEFLATE REQUIRED IMPORTED_TARGET libdeflate)
find_package(nlohmann_json 3.10 REQUIRED)
find_package(glm REQUIRED)
find_package(Threads REQUIRED)

# Data files compiled in (Lua scripts, the OpenAPI document, the scene schema).
include(cmake/embed_text.cmake)

add_subdirectory(core)
add_subdirectory(api)
add_subdirectory(server)
# The sanitizer presets leave the benchmark out: nothing tests it, and it
# only costs them build time.
option(RT_BENCH "Build rt-bench" ON)
if(RT_BENCH AND EXISTS ${PROJECT_SOURCE_DIR}/bench/CMakeLists.txt)
  add_subdirectory(bench)
endif()

include(CTest)
if(BUILD_TESTING)
  add_subdirectory(tests)
endif()
