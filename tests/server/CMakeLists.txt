# Integration tests: the real rt-server binary on a loopback ephemeral port.
add_executable(rt_server_tests
  api_test.cpp
  load_test.cpp
)
target_link_libraries(rt_server_tests PRIVATE
  GTest::gtest_main rt_core nlohmann_json::nlohmann_json PkgConfig::HTTPLIB rt_warnings)
target_compile_definitions(rt_server_tests PRIVATE
  RT_SERVER_BIN="$<TARGET_FILE:rt-server>"
  RT_RENDER_BIN="$<TARGET_FILE:rt-render>"
  RT_TEST_DATA="${RT_TEST_DATA}"
  RT_TEST_ARTIFACTS="${RT_TEST_ARTIFACTS}"
  RT_WEB_DIR="${PROJECT_SOURCE_DIR}/server/web"
  RT_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/server/examples")
add_dependencies(rt_server_tests rt-server rt-render)
gtest_discover_tests(rt_server_tests PROPERTIES TIMEOUT 120 LABELS server)
