# rt-bench: render and ray-query throughput of our core against Embree on the
# scenes of tests/data/bench. A benchmark, not a test: nothing here runs in CTest.
# Only rt-bench links Embree; without it the embree-* implementations are left out.
add_executable(rt-bench
  bench_main.cpp
  ray_recorder.cpp
  mesh_scenes.cpp
  trace_ours.cpp
)
target_link_libraries(rt-bench PRIVATE rt_scene_codecs rt_core rt_warnings)
target_compile_definitions(rt-bench PRIVATE RT_BENCH_DATA="${PROJECT_SOURCE_DIR}/tests/data")

find_package(embree 3 QUIET)
if(embree_FOUND)
  message(STATUS "rt-bench: Embree ${embree_VERSION} found, building the embree-trace implementations")
  target_sources(rt-bench PRIVATE trace_embree.cpp)
  target_link_libraries(rt-bench PRIVATE embree)
  target_compile_definitions(rt-bench PRIVATE RT_BENCH_EMBREE=1)
else()
  message(STATUS "rt-bench: Embree 3 not found (apt-get install libembree-dev), building without it")
endif()
