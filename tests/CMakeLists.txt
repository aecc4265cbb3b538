find_package(GTest REQUIRED)
include(GoogleTest)

# Where golden-image tests write actual / expected / diff images on failure.
set(RT_TEST_ARTIFACTS ${CMAKE_BINARY_DIR}/test-artifacts)
set(RT_TEST_DATA ${CMAKE_CURRENT_SOURCE_DIR}/data)

foreach(area core api server redis browser fuzz)
  if(EXISTS ${CMAKE_CURRENT_SOURCE_DIR}/${area}/CMakeLists.txt)
    add_subdirectory(${area})
  endif()
endforeach()
