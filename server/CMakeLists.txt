add_executable(rt-render rt_render.cpp)
target_link_libraries(rt-render PRIVATE rt_scene_codecs rt_core rt_warnings)

add_executable(rt-compare rt_compare.cpp)
target_link_libraries(rt-compare PRIVATE rt_core rt_warnings)
