#pragma once
// Turns a render's passes and tiles into previews (issue 12): after each pass
// the mean of the samples so far; while the first pass runs long, the tiles
// it has finished, at most once an interval, the rest transparent.

#include <chrono>
#include <functional>
#include <mutex>
#include <vector>

#include "core/image.h"
#include "core/renderer.h"

namespace rt::server {

class PreviewMaker {
 public:
  // Receives each preview: the mean radiance, the rendered-pixel flags (empty
  // = every pixel), the pass it shows (1-based), its samples per pixel, and
  // whether it is partial (tiles of a pass still running). Called from the
  // render threads (partial ones) or the render()'s thread (passes), never
  // two at once.
  using Publish = std::function<void(HdrImage mean, std::vector<std::uint8_t> rendered, int pass, int samples,
                                     bool partial)>;

  PreviewMaker(int width, int height, std::chrono::milliseconds interval, Publish publish);

  // render()'s PassFn: every pass but the last becomes a preview (the last
  // one is the final image, which the job publishes itself).
  void on_pass(const PassInfo& info, const HdrImage& mean);
  // render()'s TileFn: during the first pass, once `interval` (longer for
  // images over 2 megapixels: preview_maker.cpp) has passed
  // since the render started and since the last partial preview, the tiles
  // done so far become one.
  void on_tile(const PixelRect& rect, SampleRange range, const HdrImage& sum);

 private:
  void publish_partial_locked(const HdrImage& sum, int samples);

  int width_, height_;
  std::chrono::milliseconds interval_;
  Publish publish_;
  std::chrono::steady_clock::time_point start_, last_;
  std::mutex mu_;                  // done_, last_; serialises partial previews
  std::vector<PixelRect> done_;    // tiles of the first pass done so far
  bool first_pass_over_ = false;
};

}  // namespace rt::server
