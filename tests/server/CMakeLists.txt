# Integration tests: the real rt-server binary on a loopback ephemeral port.
add_executable(rt_server_tests
  api_test.cpp
  fault_test.cpp
  gltf_test.cpp
  grading_test.cpp
  hostile_test.cpp
  load_test.cpp
  progressive_test.cpp
  rt_grade_test.cpp
  triangle_limits_test.cpp
)
target_link_libraries(rt_server_tests PRIVATE
  GTest::gtest_main rt_core nlohmann_json::nlohmann_json PkgConfig::HTTPLIB rt_warnings)
target_compile_definitions(rt_server_tests PRIVATE
  RT_SERVER_BIN="$<TARGET_FILE:rt-server>"
  RT_RENDER_BIN="$<TARGET_FILE:rt-render>"
  RT_GRADE_BIN="$<TARGET_FILE:rt-grade>"
  RT_TEST_DATA="${RT_TEST_DATA}"
  RT_TEST_ARTIFACTS="${RT_TEST_ARTIFACTS}"
  RT_WEB_DIR="${PROJECT_SOURCE_DIR}/server/web"
  RT_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/server/examples")
add_dependencies(rt_server_tests rt-server rt-render rt-grade)
gtest_discover_tests(rt_server_tests PROPERTIES TIMEOUT 120 LABELS server)

# Real responses of every operation of the served OpenAPI document against
# its response schemas (status, content type, JSON bodies with $refs, event
# data, headers): python3-jsonschema, as tests/api/validate_openapi.py.
add_test(NAME server.openapi_responses
  COMMAND ${RT_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/openapi_responses.py
    --server $<TARGET_FILE:rt-server>
    --examples ${PROJECT_SOURCE_DIR}/server/examples
    --web ${PROJECT_SOURCE_DIR}/server/web
    --work ${RT_TEST_ARTIFACTS}/openapi-responses)
set_tests_properties(server.openapi_responses PROPERTIES TIMEOUT 300 LABELS server)

# The wrk load test of scripts/load.sh, short form (10 s; the 60 s figures are
# in docs/RELIABILITY.md). Alone on the machine: its latencies are measured.
find_program(RT_WRK wrk)
if(RT_WRK)
  add_test(NAME load.wrk_10s COMMAND ${PROJECT_SOURCE_DIR}/scripts/load.sh 10 $<TARGET_FILE:rt-server>)
  set_tests_properties(load.wrk_10s PROPERTIES LABELS load TIMEOUT 240 RUN_SERIAL TRUE)
endif()
