// World, construction: the ISA strategy chosen once, then the parts.
#include "core/accel/world.h"

#include <algorithm>
#include <thread>
#include <utility>

#include <glm/geometric.hpp>

namespace rt {

World::World(const Scene& scene, Mode mode, TriangleBvh::Layout layout, int build_threads)
    : scene_(scene),
      isa_(isa_for(mode)),
      objects_(scene, mode != Mode::tree && AnalyticObjects::packet_cost(scene) <= AnalyticObjects::kPacketMaxCost,
               isa_),
      triangles_(scene, layout, resolve_threads(build_threads), mode != Mode::tree, isa_) {
  std::vector<Light> lights = scene.lights;
  for (Light& l : lights) l.direction = glm::normalize(l.direction);
  light_set_ = std::make_unique<const LightSet>(scene, std::move(lights));
}

// `best` runs the widest the CPU has; `packets8` stops at AVX2, `packets4`
// at SSE; `tree` has no packets (its tree walks one ray at a time).
IsaStrategy World::isa_for(Mode mode) {
  switch (mode) {
    case Mode::best: return IsaStrategy::widest(IsaStrategy::Isa::avx512);
    case Mode::packets8: return IsaStrategy::widest(IsaStrategy::Isa::avx2);
    case Mode::packets4:
    case Mode::tree: break;
  }
  return IsaStrategy{IsaStrategy::Isa::sse};
}

// RenderOptions::threads' convention: 0 (or less) is every hardware thread.
unsigned World::resolve_threads(int build_threads) {
  if (build_threads > 0) return static_cast<unsigned>(build_threads);
  return std::max(1u, std::thread::hardware_concurrency());
}

}  // namespace rt
