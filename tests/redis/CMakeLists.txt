# The shared Redis queue with real processes: each test starts its own
# redis-server on a free loopback port, rt-server processes and workers.
find_program(RT_REDIS_SERVER redis-server)
if(NOT RT_REDIS_SERVER)
  message(WARNING "redis-server not found (apt-get install redis-server): the tests/redis tests are left out")
  return()
endif()

add_executable(rt_redis_tests redis_cluster_test.cpp)
target_link_libraries(rt_redis_tests PRIVATE
  GTest::gtest_main rt_server_lib rt_core nlohmann_json::nlohmann_json PkgConfig::HTTPLIB rt_warnings)
target_compile_definitions(rt_redis_tests PRIVATE
  RT_SERVER_BIN="$<TARGET_FILE:rt-server>"
  RT_RENDER_BIN="$<TARGET_FILE:rt-render>"
  RT_REDIS_SERVER_BIN="${RT_REDIS_SERVER}"
  RT_TEST_DATA="${RT_TEST_DATA}"
  RT_TEST_ARTIFACTS="${RT_TEST_ARTIFACTS}"
  RT_EXAMPLES_DIR="${PROJECT_SOURCE_DIR}/server/examples")
add_dependencies(rt_redis_tests rt-server rt-render)
# Serial: they time recovery (idle times, leases), which a loaded machine blurs.
gtest_discover_tests(rt_redis_tests PROPERTIES TIMEOUT 120 LABELS redis RUN_SERIAL TRUE)
