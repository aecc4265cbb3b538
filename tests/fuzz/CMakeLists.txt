# Fuzz targets: each <name>.cpp defines LLVMFuzzerTestOneInput.
#
# With clang and -DRT_FUZZ=ON (the "fuzz" preset, which also instruments every
# library with coverage, ASan and UBSan): libFuzzer executables fuzz_<name>,
# run by scripts/fuzz.sh. In every build: rt_fuzz_replay_<name> and a CTest
# test that replays the regression inputs (regressions/<name>/, crashes the
# fuzzers found) and the seeds through the same function.
option(RT_FUZZ "Build the libFuzzer targets (clang only; use the fuzz preset)" OFF)

set(RT_FUZZ_TARGETS scene_text scene_triangles scene_json scene_validate decode_image http gltf)
set(RT_FUZZ_LIBS_scene_text rt_scene_codecs)
set(RT_FUZZ_LIBS_scene_triangles rt_scene_codecs nlohmann_json::nlohmann_json)
set(RT_FUZZ_LIBS_scene_json rt_scene_codecs nlohmann_json::nlohmann_json)
set(RT_FUZZ_LIBS_scene_validate rt_api rt_scene_codecs rt_core)
set(RT_FUZZ_LIBS_decode_image rt_core)
set(RT_FUZZ_LIBS_http rt_server_lib rt_api PkgConfig::HTTPLIB)
set(RT_FUZZ_LIBS_gltf rt_scene_codecs)
# Which seed folders each target starts from (tests/fuzz/seeds/ and the test data).
set(RT_FUZZ_SEEDS_scene_text seeds/text)
set(RT_FUZZ_SEEDS_scene_triangles seeds/triangles)
set(RT_FUZZ_SEEDS_scene_json seeds/json)
set(RT_FUZZ_SEEDS_scene_validate seeds/text seeds/json)
set(RT_FUZZ_SEEDS_decode_image seeds/image)
set(RT_FUZZ_SEEDS_http seeds/http)
set(RT_FUZZ_SEEDS_gltf seeds/gltf)

set(RT_FUZZ_ENABLED OFF)
if(RT_FUZZ)
  if(CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    set(RT_FUZZ_ENABLED ON)
  else()
    message(WARNING "RT_FUZZ needs clang (cmake --preset fuzz); building only the regression replays")
  endif()
endif()

if(RT_FUZZ_ENABLED)
  add_custom_target(rt_fuzzers)
endif()

foreach(t ${RT_FUZZ_TARGETS})
  add_executable(rt_fuzz_replay_${t} ${t}.cpp replay_main.cpp)
  target_link_libraries(rt_fuzz_replay_${t} PRIVATE ${RT_FUZZ_LIBS_${t}} rt_warnings)
  target_compile_definitions(rt_fuzz_replay_${t} PRIVATE RT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  set(seeds "")
  foreach(s ${RT_FUZZ_SEEDS_${t}})
    list(APPEND seeds ${CMAKE_CURRENT_SOURCE_DIR}/${s})
  endforeach()
  add_test(NAME fuzz.replay.${t}
           COMMAND rt_fuzz_replay_${t} ${CMAKE_CURRENT_SOURCE_DIR}/regressions/${t} ${seeds})
  set_tests_properties(fuzz.replay.${t} PROPERTIES LABELS fuzz TIMEOUT 120)

  if(RT_FUZZ_ENABLED)
    add_executable(fuzz_${t} ${t}.cpp)
    target_link_libraries(fuzz_${t} PRIVATE ${RT_FUZZ_LIBS_${t}} rt_warnings)
    target_compile_definitions(fuzz_${t} PRIVATE RT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
    if(t STREQUAL "decode_image")
      target_sources(fuzz_${t} PRIVATE stb_image_impl.cpp)
      target_link_libraries(fuzz_${t} PRIVATE PkgConfig::STB)
    endif()
    add_dependencies(rt_fuzzers fuzz_${t})
  endif()
endforeach()

# The course scenes and the tests' own scenes seed the scene targets too.
add_test(NAME fuzz.replay.course_scenes
         COMMAND rt_fuzz_replay_scene_validate ${RT_TEST_DATA}/course ${RT_TEST_DATA}/scenes
                 ${PROJECT_SOURCE_DIR}/server/examples)
set_tests_properties(fuzz.replay.course_scenes PROPERTIES LABELS fuzz TIMEOUT 120)

# Where the sanitizer presets' test runs write their reports (CMakePresets.json).
file(MAKE_DIRECTORY ${CMAKE_BINARY_DIR}/sanitizer-logs)
