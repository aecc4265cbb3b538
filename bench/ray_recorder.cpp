#include "bench/ray_recorder.h"

#include <algorithm>
#include <array>
#include <limits>

#include "core/render/camera_rays.h"
#include "core/integrators/query_log.h"
#include "core/integrators/whitted_integrator.h"

namespace rt::bench {
namespace {

// Keeps every query the integrator reports, with its sort key.
class Recorder final : public QueryLog {
 public:
  explicit Recorder(RaySet& out) : out_(out) {}

  void nearest(const Ray* rays, int n, int depth) override {
    for (int i = 0; i < n; ++i) {
      out_.nearest.push_back(TraceRay{rays[i], 0.0f, std::numeric_limits<float>::infinity()});
      nearest_key_.push_back(depth);
    }
  }
  void shadow(const Ray* rays, const float* t_max, int n, int light) override {
    for (int i = 0; i < n; ++i) {
      out_.shadow.push_back(TraceRay{rays[i], 0.0f, t_max[i]});
      shadow_key_.push_back(light);
    }
  }

  // Sorts each stream stably by its key (nearest: depth; shadow: light), so
  // that consecutive rays are alike, as a packet tracer wants them.
  void sort_streams() {
    sort_by_key(out_.nearest, nearest_key_);
    sort_by_key(out_.shadow, shadow_key_);
  }

 private:
  static void sort_by_key(std::vector<TraceRay>& rays, const std::vector<int>& key) {
    std::vector<std::size_t> idx(rays.size());
    for (std::size_t i = 0; i < idx.size(); ++i) idx[i] = i;
    std::stable_sort(idx.begin(), idx.end(), [&](std::size_t a, std::size_t b) { return key[a] < key[b]; });
    std::vector<TraceRay> sorted;
    sorted.reserve(rays.size());
    for (const std::size_t i : idx) sorted.push_back(rays[i]);
    rays = std::move(sorted);
  }

  RaySet& out_;
  std::vector<int> nearest_key_;
  std::vector<int> shadow_key_;
};

}  // namespace

RaySet record_rays(const World& world, const RenderOptions& options) {
  const Scene& scene = world.scene();
  RaySet out;
  Recorder rec(out);
  WhittedIntegrator integrator(world, options);
  integrator.set_log(&rec);
  const CameraRays camera(scene);
  constexpr int kBatch = RadianceIntegrator::kBatch;
  std::array<Ray, kBatch> rays;
  std::array<PixelSample, kBatch> ids;
  std::array<glm::vec3, kBatch> radiance;  // unused: only the queries matter
  int n = 0;
  auto flush = [&] {
    if (n > 0) integrator.li_batch(rays.data(), ids.data(), n, radiance.data());
    n = 0;
  };
  // Tiles and the batches within them as render_rect makes them (one sample
  // a pixel, the pixel centre).
  const int tile = std::max(1, options.tile_size);
  for (int y0 = 0; y0 < scene.height; y0 += tile) {
    for (int x0 = 0; x0 < scene.width; x0 += tile) {
      for (int y = y0; y < std::min(y0 + tile, scene.height); ++y) {
        for (int x = x0; x < std::min(x0 + tile, scene.width); ++x) {
          rays[static_cast<std::size_t>(n)] = camera.at(x, y);
          ids[static_cast<std::size_t>(n)] = PixelSample{static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y), 0};
          if (++n == kBatch) flush();
        }
      }
      flush();
    }
  }
  rec.sort_streams();
  return out;
}

}  // namespace rt::bench
