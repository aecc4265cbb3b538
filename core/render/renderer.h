#pragma once
// Renders a scene into a linear HDR framebuffer in square tiles on a set of
// threads, Scene::samples camera rays a pixel (SCENE.md §7). Every pixel
// sample is computed independently of the schedule, and each pixel's samples
// are summed in index order, so output is byte-identical for any thread
// count, tile size, or split into passes.

#include <atomic>
#include <cstddef>
#include <cstdint>
#include <functional>

#include "core/image/image.h"
#include "core/render/pixel_variance.h"
#include "core/render/render_options.h"
#include "core/scene/scene.h"

namespace rt {

// Called after each finished tile of each pass with (work done, work in
// all, rays traced so far), from the render threads, possibly
// concurrently: it must be thread-safe and quick. Work is counted in
// tile-samples: a tile's pass of k samples a pixel is k units, so `total` is
// tiles x samples (for one sample: tiles, as before samples existed), scaled
// down by a common factor if that would not fit an int.
using ProgressFn = std::function<void(int done, int total, std::uint64_t rays)>;

struct RenderStats {
  std::uint64_t rays = 0;   // camera + secondary + shadow rays traced
  double render_ms = 0.0;   // wall time of the render
  bool cancelled = false;   // stopped by the cancel token; the image is incomplete
};

class World;

// A rectangle of pixels: x0 <= x < x1, y0 <= y < y1.
struct PixelRect {
  int x0 = 0, y0 = 0, x1 = 0, y1 = 0;
};

// Samples [first, first + count) of each pixel.
struct SampleRange {
  int first = 0;
  int count = 1;
};

struct RectStats {
  std::uint64_t rays = 0;
  bool cancelled = false;
};

// Adds the linear radiance of samples [first, first+count) of each pixel of
// rect to sum (3 floats a pixel, stride floats a row); first == 0 writes
// instead of adding. Each pixel's samples are added in index order, so
// passes summed in order give the same floats as one pass, and the same
// floats as render() before its division by the sample count: this is what
// render() runs per tile and pass, and what a distributed worker runs per tile.
// `cancel` (optional) is polled per pixel. `moments` (optional, laid out as
// `sum`: one per float of it) gets the same radiances in double, in the same
// order (add_sample, core/render/pixel_variance.h): what becomes the variance
// of the mean.
RectStats render_rect(const World& world, const RenderOptions& options, const PixelRect& rect, SampleRange range,
                      float* sum, std::size_t stride, const std::atomic<bool>* cancel = nullptr,
                      SampleMoments* moments = nullptr);

// After each pass of a progressive render: pass is 1-based, of `passes`;
// samples_done of samples_total per pixel are in.
struct PassInfo {
  int pass = 0, passes = 0, samples_done = 0, samples_total = 0;
};
// Called on the thread that called render(), between passes (no render
// thread runs meanwhile); mean_so_far is the mean radiance of the samples
// done, and after the last pass it is the final image.
using PassFn = std::function<void(const PassInfo&, const HdrImage& mean_so_far)>;

// After each finished tile of each pass (live previews of a long pass), from
// the render thread that rendered it, possibly concurrently: `sum` is the
// whole framebuffer of sums. During the call, the pixels of `rect` and of
// every tile of this pass whose TileFn call has begun hold the sums of
// samples [0, range.first + range.count) and stay unchanged until the pass
// ends (a caller that orders its calls by a lock may read them all); the
// other pixels are being written.
using TileFn = std::function<void(const PixelRect& rect, SampleRange range, const HdrImage& sum)>;

// What a caller of render() may listen to, stop it with, or receive besides
// the image. Every member is optional: a default RenderHooks{} renders
// silently to the end. Pointers must stay valid until render() returns.
struct RenderHooks {
  // Called after each finished tile of each pass, from the render threads,
  // possibly concurrently (see ProgressFn): thread-safe and quick.
  ProgressFn progress{};
  // Polled per pixel: once set, the render stops within one pixel's time on
  // every thread, and stats->cancelled says the image is incomplete.
  const std::atomic<bool>* cancel = nullptr;
  // Receives the rays traced, the wall time (milliseconds) and whether the
  // render was cancelled; written once, on the calling thread, at the end.
  RenderStats* stats = nullptr;
  // With on_pass, the samples go in passes of pass_schedule(samples)
  // (core/render/pass_schedule.h) and on_pass sees each pass's mean, on the
  // calling thread, between passes (see PassFn); the final image is
  // bit-identical either way.
  PassFn on_pass{};
  // After each finished tile of each pass, from the render thread that
  // rendered it, possibly concurrently (see TileFn).
  TileFn on_tile{};
  // With more than one sample a pixel, receives the per-pixel variance of
  // the image's mean (core/render/pixel_variance.h), from sums of squares
  // kept beside the sums; with one sample it is left empty (0 x 0).
  HdrImage* variance = nullptr;
};

// The image: per pixel, the sum of its Scene::samples samples divided by
// their number (one sample: exactly that sample). `hooks` adds progress,
// cancellation, statistics, passes, tiles and the variance (RenderHooks).
[[nodiscard]] HdrImage render(const Scene& scene, const RenderOptions& options, const RenderHooks& hooks = {});

}  // namespace rt
