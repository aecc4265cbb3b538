# End-to-end tests of the browser frontend (server/web/): headless Debian
# chromium driven by playwright-core (tests/browser/package.json, installed by
# ./test.sh with `npm ci`) against a real rt-server on a loopback port.
# One CTest test per *.test.mjs file; screenshots go to build/browser-artifacts/.
find_program(RT_NODE node)
if(NOT RT_NODE)
  message(STATUS "browser tests: node not found, not registered")
  return()
endif()

set(RT_BROWSER_ARTIFACTS ${CMAKE_BINARY_DIR}/browser-artifacts)
foreach(name render validation cancel compare gallery grade token onscreen exposure preview preview_path gltf)
  add_test(NAME browser_${name} COMMAND ${RT_NODE} --test ${CMAKE_CURRENT_SOURCE_DIR}/${name}.test.mjs)
  set_tests_properties(browser_${name} PROPERTIES
    ENVIRONMENT "RT_SERVER=$<TARGET_FILE:rt-server>;RT_WEB_DIR=${PROJECT_SOURCE_DIR}/server/web;RT_EXAMPLES_DIR=${PROJECT_SOURCE_DIR}/server/examples;RT_ARTIFACTS=${RT_BROWSER_ARTIFACTS}"
    WORKING_DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}
    TIMEOUT 180
    LABELS browser)
endforeach()
