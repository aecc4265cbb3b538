#include "server/jobs/preview_maker.h"

#include <algorithm>
#include <cstddef>
#include <cstdint>

namespace rt::server {
namespace {

// A partial preview copies the whole image on a render thread (many times
// slower under a sanitizer), so past 2 megapixels the interval grows with
// the pixel count: the copies then cost the same share of a render thread
// whatever the size, and a cancel that comes while a large first pass runs
// is not held up behind a copy every half second.
std::chrono::milliseconds scaled_interval(int width, int height, std::chrono::milliseconds interval) {
  constexpr double kPixelsPerInterval = 2.0e6;
  const double pixels = static_cast<double>(width) * static_cast<double>(height);
  const double scale = std::max(1.0, pixels / kPixelsPerInterval);
  return std::chrono::milliseconds(static_cast<std::int64_t>(static_cast<double>(interval.count()) * scale));
}

}  // namespace

PreviewMaker::PreviewMaker(int width, int height, std::chrono::milliseconds interval, Publish publish)
    : width_(width),
      height_(height),
      interval_(scaled_interval(width, height, interval)),
      publish_(std::move(publish)),
      start_(std::chrono::steady_clock::now()),
      last_(start_) {}

void PreviewMaker::on_pass(const PassInfo& info, const HdrImage& mean) {
  {
    std::lock_guard lock(mu_);
    first_pass_over_ = true;
    done_.clear();
    done_.shrink_to_fit();
    buffer_.reset();  // the partial previews made from it keep it while they live
  }
  if (info.pass >= info.passes) return;
  PreviewPixels pixels;  // mean is render()'s buffer, valid during this call only
  pixels.mean.width = mean.width;
  pixels.mean.height = mean.height;
  pixels.mean.rgb.assign(mean.rgb.begin(), mean.rgb.end());
  publish_(std::move(pixels), info.pass, info.samples_done, false);
}

void PreviewMaker::on_tile(const PixelRect& rect, SampleRange range, const HdrImage& sum) {
  if (range.first != 0) return;  // later passes refine a whole image already shown
  const auto now = std::chrono::steady_clock::now();
  std::lock_guard lock(mu_);
  if (first_pass_over_) return;
  done_.push_back(rect);
  if (buffer_) write_tile_locked(rect, sum, range.count);
  if (now - start_ < interval_ || now - last_ < interval_) return;
  last_ = now;
  if (!buffer_) {
    // The first partial preview: the buffer, and the tiles done before it.
    buffer_ = std::make_shared<PartialBuffer>();
    buffer_->mean.width = width_;
    buffer_->mean.height = height_;
    buffer_->mean.rgb.resize(static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_) * 3);
    for (const PixelRect& t : done_) write_tile_locked(t, sum, range.count);
  }
  PreviewPixels pixels;
  pixels.partial = buffer_;
  pixels.tiles = done_;
  publish_(std::move(pixels), 1, range.count, true);
}

// The tiles in done_ are finished for this pass: no render thread writes
// their pixels of `sum` again before the pass ends, and this runs inside the
// pass (on a render thread, in its tile callback), so reading them is safe.
// Their writers registered them under mu_, which orders those writes before
// this. The buffer's pixels of the tile are written here once and never
// again, and a preview reads only the tiles listed when it was made (after
// they were written, under mu_): the encoder and the tiles still being
// written share the buffer without touching the same floats.
void PreviewMaker::write_tile_locked(const PixelRect& t, const HdrImage& sum, int samples) {
  FloatBuffer& mean = buffer_->mean.rgb;
  const float d = static_cast<float>(samples);
  for (int y = t.y0; y < t.y1; ++y) {
    const std::size_t first = (static_cast<std::size_t>(y) * static_cast<std::size_t>(width_) + t.x0) * 3;
    const std::size_t last = first + static_cast<std::size_t>(t.x1 - t.x0) * 3;
    for (std::size_t i = first; i < last; ++i) mean[i] = samples == 1 ? sum.rgb[i] : sum.rgb[i] / d;
  }
}

}  // namespace rt::server
