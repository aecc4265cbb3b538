#pragma once
// Renders a scene into a linear HDR framebuffer in square tiles on a set of
// threads. Every pixel is computed independently of the schedule, so output
// is byte-identical for any thread count.

#include <atomic>
#include <cstdint>
#include <functional>

#include "core/image.h"
#include "core/render_options.h"
#include "core/scene.h"

namespace rt {

// Called after each finished tile with (tiles done, tiles in all, rays traced
// so far), from the render threads, possibly concurrently: it must be
// thread-safe and quick.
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

struct RectStats {
  std::uint64_t rays = 0;
  bool cancelled = false;
};

// Renders one rectangle on the calling thread into `out` (3 floats a pixel,
// `out_stride` floats from one row of the rectangle to the next). Its pixels
// are bit-identical to the same pixels of render(): this is what render()
// runs per tile, and what a distributed worker runs per tile.
RectStats render_rect(const World& world, const RenderOptions& options, const PixelRect& rect, float* out,
                      std::size_t out_stride, const std::atomic<bool>* cancel = nullptr);

// `cancel` (optional) is polled per pixel, so a set token stops the render
// within one pixel's time on every thread.
[[nodiscard]] HdrImage render(const Scene& scene, const RenderOptions& options,
                              const ProgressFn& progress = {},
                              const std::atomic<bool>* cancel = nullptr,
                              RenderStats* stats = nullptr);

}  // namespace rt
