#include "core/renderer.h"

#include <algorithm>
#include <array>
#include <chrono>
#include <thread>
#include <vector>

#include "core/camera_rays.h"
#include "core/huge_pages.h"
#include "core/integrator.h"
#include "core/world.h"

namespace rt {
namespace {

struct TileGrid {
  int size, cols, rows;
  [[nodiscard]] int count() const { return cols * rows; }
};

// Sizes `rgb` to n floats, left unwritten: every pixel is written by its
// tile (a cancelled render's image is never used), so the pages are first
// touched by the render threads, in parallel, and in huge pages.
void allocate_framebuffer(FloatBuffer& rgb, std::size_t n) {
  rgb.clear();
  rgb.reserve(n);
  advise_huge_pages(rgb.data(), n * sizeof(float));
  rgb.resize(n);
}

}  // namespace

RectStats render_rect(const World& world, const RenderOptions& options, const PixelRect& rect, float* out,
                      std::size_t out_stride, const std::atomic<bool>* cancel) {
  const Scene& scene = world.scene();
  const CameraRays camera(scene);
  WhittedIntegrator whitted(world, options);
  RectStats stats;
  std::uint64_t flat_rays = 0;
  // Pixels go kBatch at a time in row-major order through li_batch or
  // flat_colors (li_batch: the same values as li() per pixel).
  std::array<Ray, WhittedIntegrator::kBatch> rays;
  std::array<glm::vec3, WhittedIntegrator::kBatch> colors;
  std::array<float*, WhittedIntegrator::kBatch> dest;
  int n = 0;
  auto flush = [&] {
    if (scene.integrator == Integrator::flat) {
      flat_colors(world, rays.data(), n, colors.data());
      flat_rays += static_cast<std::uint64_t>(n);
    } else {
      whitted.li_batch(rays.data(), n, colors.data());
    }
    for (int i = 0; i < n; ++i) {
      dest[i][0] = colors[i].r;
      dest[i][1] = colors[i].g;
      dest[i][2] = colors[i].b;
    }
    n = 0;
  };
  for (int y = rect.y0; y < rect.y1; ++y) {
    float* row = out + static_cast<std::size_t>(y - rect.y0) * out_stride;
    for (int x = rect.x0; x < rect.x1; ++x) {
      if (cancel != nullptr && cancel->load(std::memory_order_relaxed)) {
        stats.cancelled = true;
        stats.rays = whitted.rays() + flat_rays;
        return stats;
      }
      rays[n] = camera.at(x, y);
      dest[n] = row + static_cast<std::size_t>(x - rect.x0) * 3;
      if (++n == WhittedIntegrator::kBatch) flush();
    }
  }
  flush();
  stats.rays = whitted.rays() + flat_rays;
  return stats;
}

HdrImage render(const Scene& scene, const RenderOptions& options, const ProgressFn& progress,
                const std::atomic<bool>* cancel, RenderStats* stats) {
  const auto start = std::chrono::steady_clock::now();
  HdrImage img;
  img.width = scene.width;
  img.height = scene.height;
  allocate_framebuffer(img.rgb, static_cast<std::size_t>(scene.width) * scene.height * 3);

  const World world(scene);
  const int tile = std::max(1, options.tile_size);
  const TileGrid grid{tile, (scene.width + tile - 1) / tile, (scene.height + tile - 1) / tile};

  int threads = options.threads > 0 ? options.threads
                                    : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  threads = std::clamp(threads, 1, std::max(1, grid.count()));

  std::atomic<int> next{0};
  std::atomic<int> done{0};
  std::atomic<std::uint64_t> rays{0};
  std::atomic<bool> stopped{false};

  auto worker = [&] {
    for (;;) {
      const int t = next.fetch_add(1, std::memory_order_relaxed);
      if (t >= grid.count()) break;
      PixelRect rect;
      rect.x0 = (t % grid.cols) * tile;
      rect.y0 = (t / grid.cols) * tile;
      rect.x1 = std::min(rect.x0 + tile, scene.width);
      rect.y1 = std::min(rect.y0 + tile, scene.height);
      float* origin = &img.rgb[(static_cast<std::size_t>(rect.y0) * scene.width + rect.x0) * 3];
      const RectStats rs = render_rect(world, options, rect, origin, static_cast<std::size_t>(scene.width) * 3, cancel);
      const std::uint64_t total_rays = rays.fetch_add(rs.rays, std::memory_order_relaxed) + rs.rays;
      if (rs.cancelled) {
        stopped.store(true, std::memory_order_relaxed);
        break;
      }
      const int d = done.fetch_add(1, std::memory_order_acq_rel) + 1;
      if (progress) progress(d, grid.count(), total_rays);
    }
  };

  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(threads - 1));
  for (int i = 1; i < threads; ++i) pool.emplace_back(worker);
  worker();
  for (auto& th : pool) th.join();

  if (stats != nullptr) {
    stats->rays = rays.load();
    stats->cancelled = stopped.load();
    stats->render_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  }
  return img;
}

}  // namespace rt
