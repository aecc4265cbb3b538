#pragma once
// Records the ray set of one frame: the Whitted integrator itself
// (core/integrators/whitted_integrator.h) renders every pixel in tile order on one
// thread, batched as render_rect batches, and reports each World query it
// makes through core/integrators/query_log.h; nothing of its control flow is copied
// here. Each stream is then ordered by depth (nearest) or light (shadow),
// query order within, so that the packet tracer gets coherent packets;
// every tracer gets the same order.

#include "bench/ray_set.h"
#include "core/render/render_options.h"
#include "core/accel/world.h"

namespace rt::bench {

[[nodiscard]] RaySet record_rays(const World& world, const RenderOptions& options);

}  // namespace rt::bench
