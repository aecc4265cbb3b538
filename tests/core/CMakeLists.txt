# Renderer and codec tests. Two executables so that only the CLI tests wait
# for (and depend on) the rt-render binary.
add_executable(rt_core_tests
  analytic_test.cpp
  flip_test.cpp
  flip_nvidia_test.cpp
  frame_pool_test.cpp
  channel_table_test.cpp
  golden_test.cpp
  identity_test.cpp
  image_io_test.cpp
  light_sample_lanes_test.cpp
  mesh_image_test.cpp
  png_filter_test.cpp
  property_test.cpp
  random_scene_test.cpp
  samples_test.cpp
  scene_json_test.cpp
  scene_mesh_test.cpp
  scene_roundtrip_test.cpp
  scene_text_test.cpp
  shape_lanes_test.cpp
  specular_lanes_test.cpp
  tessellated_test.cpp
  trace_record_test.cpp
  triangle_test.cpp
)
target_link_libraries(rt_core_tests PRIVATE GTest::gtest_main rt_core rt_scene_codecs rt_warnings)
target_compile_definitions(rt_core_tests PRIVATE
  RT_TEST_DATA="${RT_TEST_DATA}"
  RT_TEST_ARTIFACTS="${RT_TEST_ARTIFACTS}")
gtest_discover_tests(rt_core_tests PROPERTIES TIMEOUT 60 LABELS core)

add_executable(rt_cli_tests cli_test.cpp)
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
  mesh_reference_test.cpp
  path_codec_test.cpp
  path_estimator_test.cpp
  path_furnace_test.cpp
  path_reference_test.cpp
  path_variance_test.cpp
)
target_link_libraries(rt_path_tests PRIVATE GTest::gtest_main rt_core rt_scene_codecs rt_warnings)
target_compile_definitions(rt_path_tests PRIVATE
  RT_TEST_DATA="${RT_TEST_DATA}"
  RT_TEST_ARTIFACTS="${RT_TEST_ARTIFACTS}")
gtest_discover_tests(rt_path_tests PROPERTIES TIMEOUT 300 LABELS "core;path")

# rt-triangle-bench: the triangle BVH's build and trace against Embree's
# native triangles (tests/core/triangle_bench.cpp; run by hand, not a test,
# so with rt-bench only: the sanitizer builds leave both out).
if(RT_BENCH)
  add_executable(rt-triangle-bench triangle_bench.cpp)
  target_link_libraries(rt-triangle-bench PRIVATE rt_core rt_warnings)
  find_package(embree 3 QUIET)
  if(embree_FOUND)
    target_link_libraries(rt-triangle-bench PRIVATE embree)
    target_compile_definitions(rt-triangle-bench PRIVATE RT_BENCH_EMBREE=1)
  endif()
endif()
