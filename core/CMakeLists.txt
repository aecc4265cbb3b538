# The renderer as a library: scene model, geometry, integrators, images.
# No HTTP and no JSON here.
add_library(rt_core STATIC
  bvh.cpp
  channel_table.cpp
  image.cpp
  flip.cpp
  frame_pool.cpp
  image_compare.cpp
  image_io.cpp
  flat_integrator.cpp
  image_thumbnail.cpp
  integrator_registry.cpp
  light_sampler.cpp
  pass_schedule.cpp
  noise_compare.cpp
  pixel_variance.cpp
  path_integrator.cpp
  pfm_decode.cpp
  png_filter.cpp
  renderer.cpp
  whitted_integrator.cpp
  world.cpp
  world_avx2.cpp
  world_avx512.cpp
  world_queries.cpp
  world_records.cpp
  world_tree.cpp
  world_meshes.cpp
  world_triangles.cpp
  triangle_bvh.cpp
)
# Only this file may use AVX2 (World calls it after checking the CPU); the
# rest of the core stays baseline x86-64.
set_source_files_properties(world_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2")
# Likewise AVX-512 (F, DQ) for the 16-wide triangle packets only.
set_source_files_properties(world_avx512.cpp PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx512dq")
target_include_directories(rt_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(rt_core
  PUBLIC glm::glm Threads::Threads
  PRIVATE rt_warnings PkgConfig::STB PkgConfig::DEFLATE)
# No fused multiply-adds, even with -march=native: contraction would change
# the bits of the per-shape arithmetic and so the rendered bytes.
target_compile_options(rt_core PRIVATE -ffp-contract=off)
if(RT_NATIVE)
  target_compile_options(rt_core PRIVATE -march=native)
endif()
