# The renderer as a library: scene model, geometry, integrators, images.
# No HTTP and no JSON here.
add_library(rt_core STATIC
  accel/bvh.cpp
  image/channel_table.cpp
  image/image.cpp
  metrics/flip.cpp
  image/frame_pool.cpp
  metrics/image_compare.cpp
  image/image_io.cpp
  integrators/flat_integrator.cpp
  image/image_thumbnail.cpp
  integrators/integrator_registry.cpp
  lights/light_sampler.cpp
  lights/light_set.cpp
  render/pass_schedule.cpp
  metrics/noise_compare.cpp
  render/pixel_variance.cpp
  integrators/path_integrator.cpp
  image/pfm_decode.cpp
  image/png_filter.cpp
  render/renderer.cpp
  integrators/whitted_integrator.cpp
  accel/world.cpp
  simd/isa_strategy.cpp
  simd/world_avx2.cpp
  simd/world_avx512.cpp
  accel/world_queries.cpp
  accel/analytic_objects.cpp
  accel/analytic_objects_queries.cpp
  accel/triangle_instances.cpp
  accel/triangle_instances_queries.cpp
  accel/triangle_bvh.cpp
)
# Only this file may use AVX2 (World calls it after checking the CPU); the
# rest of the core stays baseline x86-64.
set_source_files_properties(simd/world_avx2.cpp PROPERTIES COMPILE_OPTIONS "-mavx2")
# Likewise AVX-512 (F, DQ) for the 16-wide triangle packets only.
set_source_files_properties(simd/world_avx512.cpp PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx512dq")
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
