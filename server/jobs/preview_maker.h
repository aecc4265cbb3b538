#pragma once
// Turns a render's passes and tiles into previews (issue 12): after each pass
// the mean of the samples so far; while the first pass runs long, the tiles
// it has finished, at most once an interval, the rest transparent.
//
// The partial previews share one persistent buffer per job (PartialBuffer,
// server/jobs/preview_image.h), made at the first of them and from then on
// updated tile by tile as the first pass finishes tiles: a partial preview is
// the list of tiles done, and costs its PNG encode when (and only when) a
// client asks for it, not a full-size image and mask each time.

#include <chrono>
#include <functional>
#include <memory>
#include <mutex>
#include <vector>

#include "core/image/image.h"
#include "core/render/renderer.h"
#include "server/jobs/preview_image.h"

namespace rt::server {

class PreviewMaker {
 public:
  // Receives each preview: its pixels, the pass it shows (1-based), its
  // samples per pixel, and whether it is partial (tiles of a pass still
  // running). Called from the render threads (partial ones) or the
  // render()'s thread (passes), never two at once.
  using Publish = std::function<void(PreviewPixels pixels, int pass, int samples, bool partial)>;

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
  void write_tile_locked(const PixelRect& rect, const HdrImage& sum, int samples);

  int width_, height_;
  std::chrono::milliseconds interval_;
  Publish publish_;
  std::chrono::steady_clock::time_point start_, last_;
  std::mutex mu_;                  // done_, buffer_, last_; serialises partial previews
  std::vector<PixelRect> done_;    // tiles of the first pass done so far
  std::shared_ptr<PartialBuffer> buffer_;  // from the first partial preview to the end of the first pass
  bool first_pass_over_ = false;
};

}  // namespace rt::server
