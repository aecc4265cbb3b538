# The OpenAPI document and the scene JSON Schema (api/schemas/openapi.json, api/schemas/scene.schema.json): against the
# route table and the JSON scene decoder (rt_openapi_tests), and through a real
# JSON Schema validator, python3-jsonschema (validate_openapi.py).
# (codecs/*_test.cpp and grading/random_scene_test.cpp are built into
# rt_core_tests and rt_path_tests: tests/core/CMakeLists.txt.)

# rt_api (job_to_json, problems) when the tree has it: the tests then also
# check the bodies the server writes against their schemas.
set(RT_OPENAPI_TEST_LIBS rt_scene_codecs)
set(RT_OPENAPI_TEST_DEFS RT_TEST_DATA="${RT_TEST_DATA}" RT_API_TEST_DATA="${CMAKE_CURRENT_SOURCE_DIR}/data"
    RT_SCHEMAS_DIR="${PROJECT_SOURCE_DIR}/api/schemas")
if(TARGET rt_api)
  list(APPEND RT_OPENAPI_TEST_LIBS rt_api)
  list(APPEND RT_OPENAPI_TEST_DEFS RT_HAVE_RT_API=1)
endif()

add_executable(rt_openapi_tests http/openapi_test.cpp)
target_link_libraries(rt_openapi_tests PRIVATE GTest::gtest_main ${RT_OPENAPI_TEST_LIBS} rt_warnings)
target_compile_definitions(rt_openapi_tests PRIVATE ${RT_OPENAPI_TEST_DEFS})
gtest_discover_tests(rt_openapi_tests PROPERTIES TIMEOUT 60 LABELS api)

# Writes the documents (and decodes scenes) for validate_openapi.py.
add_executable(rt-dump-openapi http/dump_openapi.cpp)
target_link_libraries(rt-dump-openapi PRIVATE ${RT_OPENAPI_TEST_LIBS} rt_warnings)
target_compile_definitions(rt-dump-openapi PRIVATE ${RT_OPENAPI_TEST_DEFS})
set_target_properties(rt-dump-openapi PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})

add_test(NAME openapi.jsonschema
  COMMAND ${RT_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/validate_openapi.py
    --tool $<TARGET_FILE:rt-dump-openapi>
    --work ${CMAKE_CURRENT_BINARY_DIR}/openapi-check
    --data ${CMAKE_CURRENT_SOURCE_DIR}/data
    --scenes ${RT_TEST_DATA}/scenes
    --course ${RT_TEST_DATA}/course)
set_tests_properties(openapi.jsonschema PROPERTIES TIMEOUT 300 LABELS api)

# The served document through the ecosystem's linter: Redocly CLI, the version
# pinned in package.json (./test.sh runs npm ci here), recommended rules
# (redocly.yaml); any error or warning fails.
find_program(RT_NODE node)
if(RT_NODE)
  add_test(NAME openapi.redocly_lint
    COMMAND ${RT_TEST_PYTHON} ${CMAKE_CURRENT_SOURCE_DIR}/redocly_lint.py
      --tool $<TARGET_FILE:rt-dump-openapi>
      --work ${CMAKE_CURRENT_BINARY_DIR}/redocly-lint
      --redocly ${CMAKE_CURRENT_SOURCE_DIR}/node_modules/.bin/redocly
      --config ${CMAKE_CURRENT_SOURCE_DIR}/redocly.yaml)
  set_tests_properties(openapi.redocly_lint PROPERTIES TIMEOUT 300 LABELS api)
else()
  message(STATUS "openapi.redocly_lint: node not found, not registered")
endif()

# docs/API.md names exactly the routes of the OpenAPI document.
add_executable(rt_api_guide_tests http/api_guide_test.cpp)
target_link_libraries(rt_api_guide_tests PRIVATE GTest::gtest_main rt_scene_codecs rt_warnings)
target_compile_definitions(rt_api_guide_tests PRIVATE RT_API_GUIDE="${PROJECT_SOURCE_DIR}/docs/API.md")
gtest_discover_tests(rt_api_guide_tests TEST_PREFIX docs. PROPERTIES TIMEOUT 60 LABELS api)

# The glTF decoder (api/codecs/gltf/gltf_scene.cpp): mapping, bad input, file access,
# and Debian's assimp-testmodels glTF2 files (skipped when not installed).
add_executable(rt_gltf_tests codecs/gltf/gltf_scene_test.cpp ${PROJECT_SOURCE_DIR}/api/codecs/base64.cpp)
target_link_libraries(rt_gltf_tests PRIVATE GTest::gtest_main rt_scene_codecs rt_warnings)
target_compile_definitions(rt_gltf_tests PRIVATE RT_RENDER_BIN="$<TARGET_FILE:rt-render>")
add_dependencies(rt_gltf_tests rt-render)
gtest_discover_tests(rt_gltf_tests PROPERTIES TIMEOUT 60 LABELS api)
