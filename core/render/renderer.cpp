#include "core/render/renderer.h"

#include <algorithm>
#include <array>
#include <cassert>
#include <chrono>
#include <climits>
#include <memory>
#include <thread>
#include <type_traits>
#include <vector>

#include "core/render/camera_rays.h"
#include "core/render/pass_schedule.h"
#include "core/render/pixel_variance.h"
#include "core/integrators/radiance_integrator.h"
#include "core/sampling/sampler.h"
#include "core/accel/world.h"

namespace rt {
namespace {

struct TileGrid {
  int size, cols, rows;
  [[nodiscard]] int count() const { return cols * rows; }
};

// Sizes `rgb` to n floats, left unwritten: every pixel is written by its
// tile (a cancelled render's image is never used). A framebuffer comes from
// core/image/frame_pool.h: a previous render's pages, or fresh huge pages first
// touched by the render threads, in parallel.
void allocate_framebuffer(FloatBuffer& rgb, std::size_t n) {
  rgb.clear();
  rgb.resize(n);
}

// Each float of `sum` divided by the sample count n into `mean` (which may
// be `sum`): one sample is the sample itself, bit for bit.
void divide(const FloatBuffer& sum, int n, FloatBuffer& mean) {
  if (&mean != &sum) mean.resize(sum.size());
  if (n == 1) {
    if (&mean != &sum) std::copy(sum.begin(), sum.end(), mean.begin());
    return;
  }
  const float d = static_cast<float>(n);
  for (std::size_t i = 0; i < sum.size(); ++i) mean[i] = sum[i] / d;
}

// The pixels of rect of `sum` (an image `width` pixels wide) divided by n
// into the same pixels of `mean`: the floats divide() gives them.
void divide_rect(const FloatBuffer& sum, FloatBuffer& mean, const PixelRect& rect, int width, int n) {
  const float d = static_cast<float>(n);
  for (int y = rect.y0; y < rect.y1; ++y) {
    const std::size_t first = (static_cast<std::size_t>(y) * width + rect.x0) * 3;
    const std::size_t last = first + static_cast<std::size_t>(rect.x1 - rect.x0) * 3;
    if (n == 1) {
      std::copy(sum.begin() + static_cast<std::ptrdiff_t>(first), sum.begin() + static_cast<std::ptrdiff_t>(last),
                mean.begin() + static_cast<std::ptrdiff_t>(first));
    } else {
      for (std::size_t i = first; i < last; ++i) mean[i] = sum[i] / d;
    }
  }
}

}  // namespace

RectStats render_rect(const World& world, const RenderOptions& options, const PixelRect& rect, SampleRange range,
                      float* sum, std::size_t stride, const std::atomic<bool>* cancel, SampleMoments* moments) {
  assert(range.first >= 0 && range.count >= 0);
  constexpr int kBatch = RadianceIntegrator::kBatch;
  const Scene& scene = world.scene();
  const CameraRays camera(scene);
  const Sampler sampler(scene.samples, options.seed);
  const std::unique_ptr<RadianceIntegrator> integrator = make_integrator(world, options);
  RectStats stats;
  // Pixel samples go kBatch at a time, pixels in row-major order and each
  // pixel's samples in index order, through one li_batch call (a batch may
  // be one pixel's samples, which the packet paths like just as well).
  std::array<Ray, kBatch> rays;
  std::array<PixelSample, kBatch> ids;
  std::array<glm::vec2, kBatch> uv;  // each sample's point in its pixel
  std::array<glm::vec3, kBatch> colors;
  std::array<float*, kBatch> dest;
  int n = 0;
  auto flush = [&] {
    if (n == 0) return;
    camera.write_n(ids.data(), uv.data(), n, rays.data());
    integrator->li_batch(rays.data(), ids.data(), n, colors.data());
    for (int i = 0; i < n; ++i) {
      float* d = dest[static_cast<std::size_t>(i)];
      const glm::vec3& c = colors[static_cast<std::size_t>(i)];
      if (ids[static_cast<std::size_t>(i)].sample == 0) {
        d[0] = c.r;
        d[1] = c.g;
        d[2] = c.b;
      } else {
        d[0] += c.r;
        d[1] += c.g;
        d[2] += c.b;
      }
    }
    if (moments != nullptr) {
      // The same pixel slot in the moments' buffer: it sits at the same
      // offset from its origin as dest from `sum`.
      for (int i = 0; i < n; ++i) {
        SampleMoments* m = moments + (dest[static_cast<std::size_t>(i)] - sum);
        const glm::vec3& c = colors[static_cast<std::size_t>(i)];
        const int k = static_cast<int>(ids[static_cast<std::size_t>(i)].sample) + 1;
        add_sample(m[0], c.r, k);
        add_sample(m[1], c.g, k);
        add_sample(m[2], c.b, k);
      }
    }
    n = 0;
  };
  const auto first = static_cast<std::uint32_t>(range.first);
  const auto last = first + static_cast<std::uint32_t>(range.count);
  // The pixel loop twice, with the sampler's one-sample case decided
  // outside it: tested inside, the compiler hoists the pixel's rotation hash
  // (pixel_point()) out of the sample loop and computes it for every pixel
  // of a one-sample render too. False when cancelled.
  auto pixels = [&](auto centred) -> bool {
    for (int y = rect.y0; y < rect.y1; ++y) {
      float* row = sum + static_cast<std::size_t>(y - rect.y0) * stride;
      for (int x = rect.x0; x < rect.x1; ++x) {
        if (cancel != nullptr && cancel->load(std::memory_order_relaxed)) return false;
        float* pixel = row + static_cast<std::size_t>(x - rect.x0) * 3;
        for (std::uint32_t s = first; s < last; ++s) {
          const PixelSample id{static_cast<std::uint32_t>(x), static_cast<std::uint32_t>(y), s};
          if constexpr (decltype(centred)::value) {
            uv[static_cast<std::size_t>(n)] = glm::vec2(0.5f);
          } else {
            uv[static_cast<std::size_t>(n)] = sampler.pixel_point(id);
          }
          ids[static_cast<std::size_t>(n)] = id;
          dest[static_cast<std::size_t>(n)] = pixel;
          if (++n == kBatch) flush();
        }
      }
    }
    return true;
  };
  if (!(sampler.centred() ? pixels(std::true_type{}) : pixels(std::false_type{}))) {
    stats.cancelled = true;
    stats.rays = integrator->rays();
    return stats;
  }
  flush();
  stats.rays = integrator->rays();
  return stats;
}

HdrImage render(const Scene& scene, const RenderOptions& options, const ProgressFn& progress,
                const std::atomic<bool>* cancel, RenderStats* stats, const PassFn& on_pass, const TileFn& on_tile,
                HdrImage* variance) {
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

  const int samples = std::max(1, scene.samples);
  // The moments beside the sums, only when asked for and meaningful; first
  // touched by the tiles (SampleMoments has no initialiser).
  std::unique_ptr<SampleMoments[]> moments;
  const bool want_variance = variance != nullptr && samples > 1;
  if (want_variance) moments.reset(new SampleMoments[img.rgb.size()]);
  // Without a listener there is nothing to show between passes: one pass.
  const std::vector<int> schedule = on_pass ? pass_schedule(samples) : std::vector<int>{samples};
  // Progress in tile-samples, scaled so that the total fits an int.
  const long long total_work = static_cast<long long>(grid.count()) * samples;
  const long long work_scale = total_work / INT_MAX + 1;

  std::atomic<long long> work_done{0};
  std::atomic<std::uint64_t> rays{0};
  std::atomic<bool> stopped{false};
  bool divided = false;
  HdrImage mean;  // the mean so far of a pass before the last (with on_pass)
  if (variance != nullptr) *variance = HdrImage{};
  // From the moments of all the samples.
  auto finish_variance = [&] {
    if (!want_variance) return;
    variance->width = img.width;
    variance->height = img.height;
    variance->rgb.resize(img.rgb.size());
    variance_of_mean(moments.get(), img.rgb.size(), samples, variance->rgb.data());
  };

  int samples_done = 0;
  for (std::size_t pass = 0; pass < schedule.size(); ++pass) {
    const SampleRange range{samples_done, schedule[pass] - samples_done};
    const bool show_mean = on_pass && schedule[pass] != samples;
    if (show_mean && mean.rgb.empty()) {
      // One buffer for every pass's mean, first touched by the tiles.
      mean.width = img.width;
      mean.height = img.height;
      allocate_framebuffer(mean.rgb, img.rgb.size());
    }
    std::atomic<int> next{0};
    auto worker = [&] {
      for (;;) {
        const int t = next.fetch_add(1, std::memory_order_relaxed);
        if (t >= grid.count()) break;
        PixelRect rect;
        rect.x0 = (t % grid.cols) * tile;
        rect.y0 = (t / grid.cols) * tile;
        rect.x1 = std::min(rect.x0 + tile, scene.width);
        rect.y1 = std::min(rect.y0 + tile, scene.height);
        const std::size_t offset = (static_cast<std::size_t>(rect.y0) * scene.width + rect.x0) * 3;
        const RectStats rs = render_rect(world, options, rect, range, &img.rgb[offset],
                                         static_cast<std::size_t>(scene.width) * 3, cancel,
                                         want_variance ? &moments[offset] : nullptr);
        const std::uint64_t total_rays = rays.fetch_add(rs.rays, std::memory_order_relaxed) + rs.rays;
        if (rs.cancelled) {
          stopped.store(true, std::memory_order_relaxed);
          break;
        }
        // A pass before the last one shows its mean: each tile divides its own
        // pixels while they are in cache, on its own thread (no serial pass
        // over the whole image between passes).
        if (show_mean) divide_rect(img.rgb, mean.rgb, rect, scene.width, range.first + range.count);
        if (on_tile) on_tile(rect, range, img);
        const long long d = work_done.fetch_add(range.count, std::memory_order_acq_rel) + range.count;
        if (progress) progress(static_cast<int>(d / work_scale), static_cast<int>(total_work / work_scale), total_rays);
      }
    };
    std::vector<std::thread> pool;
    pool.reserve(static_cast<std::size_t>(threads - 1));
    for (int i = 1; i < threads; ++i) pool.emplace_back(worker);
    worker();
    for (auto& th : pool) th.join();
    samples_done = schedule[pass];
    if (stopped.load()) break;
    if (!on_pass) continue;
    const PassInfo info{static_cast<int>(pass) + 1, static_cast<int>(schedule.size()), samples_done, samples};
    if (samples_done == samples) {
      finish_variance();
      divide(img.rgb, samples, img.rgb);
      divided = true;
      on_pass(info, img);
    } else {
      on_pass(info, mean);  // every tile divided its pixels into it
    }
  }
  if (!divided) {
    if (!stopped.load()) finish_variance();
    divide(img.rgb, samples, img.rgb);
  }

  if (stats != nullptr) {
    stats->rays = rays.load();
    stats->cancelled = stopped.load();
    stats->render_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start).count();
  }
  return img;
}

}  // namespace rt
