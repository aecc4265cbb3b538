#pragma once
// Records the ray set of one frame: the Whitted recursion of
// core/whitted_integrator.cpp walked over every pixel in tile order on one thread,
// asking the World the same queries and keeping them. Each stream is then
// ordered by depth (nearest) or light (shadow), tile order within, so that
// the packet tracer gets coherent packets; every tracer gets the same order.

#include "bench/ray_set.h"
#include "core/render_options.h"
#include "core/world.h"

namespace rt::bench {

[[nodiscard]] RaySet record_rays(const World& world, const RenderOptions& options);

}  // namespace rt::bench
