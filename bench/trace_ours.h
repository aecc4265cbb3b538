#pragma once
// Our World's intersect/occluded over a recorded ray set, one thread.

#include "bench/ray_set.h"
#include "core/accel/world.h"

namespace rt::bench {

void trace_ours(const World& world, const RaySet& rays, TraceAnswers& out);

}  // namespace rt::bench
