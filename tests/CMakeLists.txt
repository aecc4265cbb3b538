find_package(GTest REQUIRED)
include(GoogleTest)

# Where golden-image tests write actual / expected / diff images on failure.
set(RT_TEST_ARTIFACTS ${CMAKE_BINARY_DIR}/test-artifacts)
set(RT_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)

# The interpreter of the Python tests: Debian's, for which python3-jsonschema
# is installed.
if(EXISTS /usr/bin/python3)
  set(RT_TEST_PYTHON /usr/bin/python3)
else()
  find_package(Python3 REQUIRED COMPONENTS Interpreter)
  set(RT_TEST_PYTHON ${Python3_EXECUTABLE})
endif()

foreach(area core api server redis browser fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
