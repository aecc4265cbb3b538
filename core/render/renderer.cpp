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

namespace {

// An image of width x height whose framebuffer is allocated but not written.
HdrImage unwritten_image(int width, int height) {
  HdrImage img;
  img.width = width;
  img.height = height;
  allocate_framebuffer(img.rgb, static_cast<std::size_t>(width) * height * 3);
  return img;
}

// options.threads, or one a hardware thread, but no more than there are tiles.
int thread_count(const RenderOptions& options, int tiles) {
  const int threads = options.threads > 0 ? options.threads
                                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  return std::clamp(threads, 1, std::max(1, tiles));
}

// Runs fn on `threads` threads, the calling thread one of them, and waits for all.
template <class Fn>
void run_on_threads(int threads, const Fn& fn) {
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(threads - 1));
  for (int i = 1; i < threads; ++i) pool.emplace_back(fn);
  fn();
  for (auto& th : pool) th.join();
}

// One call of render(): the framebuffers, the tile grid, the pass schedule
// and the counters that its threads share.
class TiledRender {
 public:
  TiledRender(const Scene& scene, const RenderOptions& options, const RenderHooks& hooks)
      : start_(std::chrono::steady_clock::now()),
        scene_(scene),
        options_(options),
        hooks_(hooks),
        img_(unwritten_image(scene.width, scene.height)),
        world_(scene, World::Mode::best, TriangleBvh::Layout::automatic, options.threads),
        grid_(tile_grid(scene, options)),
        threads_(thread_count(options, grid_.count())),
        samples_(std::max(1, scene.samples)),
        want_variance_(hooks.variance != nullptr && samples_ > 1),
        // Without a listener there is nothing to show between passes: one pass.
        schedule_(hooks.on_pass ? pass_schedule(samples_) : std::vector<int>{samples_}),
        total_work_(static_cast<long long>(grid_.count()) * samples_),
        work_scale_(total_work_ / INT_MAX + 1) {
    // The moments beside the sums, only when asked for and meaningful; first
    // touched by the tiles (SampleMoments has no initialiser).
    if (want_variance_) moments_.reset(new SampleMoments[img_.rgb.size()]);
    if (hooks.variance != nullptr) *hooks.variance = HdrImage{};
  }

  // Renders every pass, then divides the sums by the sample count.
  HdrImage run() {
    bool divided = false;
    int samples_done = 0;
    for (std::size_t pass = 0; pass < schedule_.size(); ++pass) {
      const SampleRange range{samples_done, schedule_[pass] - samples_done};
      const bool show_mean = hooks_.on_pass && schedule_[pass] != samples_;
      render_pass(range, show_mean);
      samples_done = schedule_[pass];
      if (stopped_.load()) break;
      if (!hooks_.on_pass) continue;
      const PassInfo info{static_cast<int>(pass) + 1, static_cast<int>(schedule_.size()), samples_done, samples_};
      if (samples_done == samples_) {
        finish_variance();
        divide(img_.rgb, samples_, img_.rgb);
        divided = true;
        hooks_.on_pass(info, img_);
      } else {
        hooks_.on_pass(info, mean_);  // every tile divided its pixels into it
      }
    }
    if (!divided) {
      if (!stopped_.load()) finish_variance();
      divide(img_.rgb, samples_, img_.rgb);
    }
    write_stats();
    return std::move(img_);
  }

 private:
  static TileGrid tile_grid(const Scene& scene, const RenderOptions& options) {
    const int tile = std::max(1, options.tile_size);
    return TileGrid{tile, (scene.width + tile - 1) / tile, (scene.height + tile - 1) / tile};
  }

  // The pixels of tile t (tiles in row-major order), clipped to the image.
  [[nodiscard]] PixelRect tile_rect(int t) const {
    PixelRect rect;
    rect.x0 = (t % grid_.cols) * grid_.size;
    rect.y0 = (t / grid_.cols) * grid_.size;
    rect.x1 = std::min(rect.x0 + grid_.size, scene_.width);
    rect.y1 = std::min(rect.y0 + grid_.size, scene_.height);
    return rect;
  }

  // Samples `range` of every tile, on every thread; with show_mean (a pass
  // before the last one, shown to on_pass), also their mean into mean_.
  void render_pass(SampleRange range, bool show_mean) {
    if (show_mean && mean_.rgb.empty()) {
      // One buffer for every pass's mean, first touched by the tiles.
      mean_ = unwritten_image(img_.width, img_.height);
    }
    std::atomic<int> next{0};
    run_on_threads(threads_, [&] { render_tiles(range, show_mean, next); });
  }

  // One thread's share of a pass: the tiles it takes from `next` until none
  // is left or the render is cancelled.
  void render_tiles(SampleRange range, bool show_mean, std::atomic<int>& next) {
    for (;;) {
      const int t = next.fetch_add(1, std::memory_order_relaxed);
      if (t >= grid_.count()) break;
      const PixelRect rect = tile_rect(t);
      const std::size_t offset = (static_cast<std::size_t>(rect.y0) * scene_.width + rect.x0) * 3;
      const RectStats rs = render_rect(world_, options_, rect, range, &img_.rgb[offset],
                                       static_cast<std::size_t>(scene_.width) * 3, hooks_.cancel,
                                       want_variance_ ? &moments_[offset] : nullptr);
      const std::uint64_t total_rays = rays_.fetch_add(rs.rays, std::memory_order_relaxed) + rs.rays;
      if (rs.cancelled) {
        stopped_.store(true, std::memory_order_relaxed);
        break;
      }
      // A pass before the last one shows its mean: each tile divides its own
      // pixels while they are in cache, on its own thread (no serial pass
      // over the whole image between passes).
      if (show_mean) divide_rect(img_.rgb, mean_.rgb, rect, scene_.width, range.first + range.count);
      if (hooks_.on_tile) hooks_.on_tile(rect, range, img_);
      const long long d = work_done_.fetch_add(range.count, std::memory_order_acq_rel) + range.count;
      if (hooks_.progress) {
        hooks_.progress(static_cast<int>(d / work_scale_), static_cast<int>(total_work_ / work_scale_), total_rays);
      }
    }
  }

  // From the moments of all the samples.
  void finish_variance() {
    if (!want_variance_) return;
    HdrImage& variance = *hooks_.variance;
    variance.width = img_.width;
    variance.height = img_.height;
    variance.rgb.resize(img_.rgb.size());
    variance_of_mean(moments_.get(), img_.rgb.size(), samples_, variance.rgb.data());
  }

  void write_stats() const {
    if (hooks_.stats == nullptr) return;
    hooks_.stats->rays = rays_.load();
    hooks_.stats->cancelled = stopped_.load();
    hooks_.stats->render_ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count();
  }

  const std::chrono::steady_clock::time_point start_;
  const Scene& scene_;
  const RenderOptions& options_;
  const RenderHooks& hooks_;
  HdrImage img_;  // the sums, divided in place into the image at the end
  const World world_;
  const TileGrid grid_;
  const int threads_;
  const int samples_;
  const bool want_variance_;
  const std::vector<int> schedule_;
  // Progress in tile-samples, scaled so that the total fits an int.
  const long long total_work_;
  const long long work_scale_;
  std::unique_ptr<SampleMoments[]> moments_;  // per float of img_.rgb, in double (with want_variance_)
  HdrImage mean_;    // the mean so far of a pass before the last (with on_pass)
  std::atomic<long long> work_done_{0};
  std::atomic<std::uint64_t> rays_{0};
  std::atomic<bool> stopped_{false};
};

}  // namespace

HdrImage render(const Scene& scene, const RenderOptions& options, const RenderHooks& hooks) {
  return TiledRender(scene, options, hooks).run();
}

}  // namespace rt
