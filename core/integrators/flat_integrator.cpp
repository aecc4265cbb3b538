#include "core/integrators/flat_integrator.h"

#include <array>
#include <optional>

#include "core/accel/world.h"

namespace rt {

void FlatIntegrator::li_batch(const Ray* rays, const PixelSample* /*ids*/, int n, glm::vec3* out) {
  std::array<std::optional<Hit>, kBatch> hits;
  world_.intersect_n(rays, n, hits.data());
  rays_ += static_cast<std::uint64_t>(n);
  const Scene& scene = world_.scene();
  for (int i = 0; i < n; ++i) {
    const std::optional<Hit>& hit = hits[static_cast<std::size_t>(i)];
    out[i] = hit ? scene.objects[hit->object].color : scene.background;
  }
}

}  // namespace rt
