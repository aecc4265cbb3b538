# Renderer and codec tests. Two executables so that only the CLI tests wait
# for (and depend on) the rt-render binary.
# Each test file sits in the room of the code it tests (tests/core/<room>/ for
# core/<room>/, tests/api/<room>/ for api/<room>/); the codec and random-scene
# tests of api/ are built into these executables all the same.
set(RT_API_TESTS ${PROJECT_SOURCE_DIR}/tests/api)
add_executable(rt_core_tests
  integrators/analytic_test.cpp
  metrics/flip_test.cpp
  metrics/flip_nvidia_test.cpp
  image/frame_pool_test.cpp
  image/channel_table_test.cpp
  integrators/golden_test.cpp
  render/identity_test.cpp
  image/image_io_test.cpp
  lights/light_sample_lanes_test.cpp
  lights/light_set_test.cpp
  materials/bsdf_test.cpp
  geometry/mesh_image_test.cpp
  image/png_filter_test.cpp
  geometry/property_test.cpp
  ${RT_API_TESTS}/grading/random_scene_test.cpp
  render/samples_test.cpp
  ${RT_API_TESTS}/codecs/scene_json_test.cpp
  ${RT_API_TESTS}/codecs/scene_mesh_test.cpp
  ${RT_API_TESTS}/codecs/scene_roundtrip_test.cpp
  ${RT_API_TESTS}/codecs/scene_text_test.cpp
  simd/shape_lanes_test.cpp
  materials/specular_lanes_test.cpp
  geometry/tessellated_test.cpp
  accel/trace_record_test.cpp
  accel/triangle_test.cpp
)
target_link_libraries(rt_core_tests PRIVATE GTest::gtest_main rt_core rt_scene_codecs rt_warnings)
target_compile_definitions(rt_core_tests PRIVATE
  RT_TEST_DATA="${RT_TEST_DATA}"
  RT_TEST_ARTIFACTS="${RT_TEST_ARTIFACTS}")
gtest_discover_tests(rt_core_tests PROPERTIES TIMEOUT 60 LABELS core)

add_executable(rt_cli_tests render/cli_test.cpp)
target_link_libraries(rt_cli_tests PRIVATE GTest::gtest_main rt_core rt_scene_codecs rt_warnings)
target_compile_definitions(rt_cli_tests PRIVATE
  RT_TEST_DATA="${RT_TEST_DATA}"
  RT_TEST_ARTIFACTS="${RT_TEST_ARTIFACTS}"
  RT_RENDER_BIN="$<TARGET_FILE:rt-render>"
  RT_COMPARE_BIN="$<TARGET_FILE:rt-compare>")
# A generator expression in a compile definition adds no build-order edge.
add_dependencies(rt_cli_tests rt-render rt-compare)
gtest_discover_tests(rt_cli_tests PROPERTIES TIMEOUT 60 LABELS core cli)

# The path integrator and homework 3's codecs (issue 13). The course
# references render full size at 64 samples: seconds each, hence the longer
# timeout; their 1024-sample variant runs only with RT_PATH_1024=1.
add_executable(rt_path_tests
  integrators/mesh_reference_test.cpp
  ${RT_API_TESTS}/codecs/path_codec_test.cpp
  integrators/path_estimator_test.cpp
  integrators/path_furnace_test.cpp
  integrators/path_reference_test.cpp
  render/path_variance_test.cpp
)
target_link_libraries(rt_path_tests PRIVATE GTest::gtest_main rt_core rt_scene_codecs rt_warnings)
target_compile_definitions(rt_path_tests PRIVATE
  RT_TEST_DATA="${RT_TEST_DATA}"
  RT_TEST_ARTIFACTS="${RT_TEST_ARTIFACTS}")
gtest_discover_tests(rt_path_tests PROPERTIES TIMEOUT 300 LABELS "core;path")

# rt-triangle-bench: the triangle BVH's build and trace against Embree's
# native triangles (tests/core/accel/triangle_bench.cpp; run by hand, not a test,
# so with rt-bench only: the sanitizer builds leave both out).
if(RT_BENCH)
  add_executable(rt-triangle-bench accel/triangle_bench.cpp)
  target_link_libraries(rt-triangle-bench PRIVATE rt_core rt_warnings)
  find_package(embree 3 QUIET)
  if(embree_FOUND)
    target_link_libraries(rt-triangle-bench PRIVATE embree)
    target_compile_definitions(rt-triangle-bench PRIVATE RT_BENCH_EMBREE=1)
  endif()
endif()
