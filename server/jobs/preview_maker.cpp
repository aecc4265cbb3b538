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
  }
  if (info.pass >= info.passes) return;
  HdrImage copy;  // mean is render()'s buffer, valid during this call only
  copy.width = mean.width;
  copy.height = mean.height;
  copy.rgb.assign(mean.rgb.begin(), mean.rgb.end());
  publish_(std::move(copy), {}, info.pass, info.samples_done, false);
}

void PreviewMaker::on_tile(const PixelRect& rect, SampleRange range, const HdrImage& sum) {
  if (range.first != 0) return;  // later passes refine a whole image already shown
  const auto now = std::chrono::steady_clock::now();
  std::lock_guard lock(mu_);
  if (first_pass_over_) return;
  done_.push_back(rect);
  if (now - start_ < interval_ || now - last_ < interval_) return;
  last_ = now;
  publish_partial_locked(sum, range.count);
}

// The tiles in done_ are finished for this pass: no render thread writes
// their pixels again before the pass ends, and this runs inside the pass
// (on a render thread, in its tile callback), so reading them is safe. Their
// writers registered them under mu_, which orders those writes before this.
void PreviewMaker::publish_partial_locked(const HdrImage& sum, int samples) {
  HdrImage mean;
  mean.width = width_;
  mean.height = height_;
  const std::size_t pixels = static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_);
  mean.rgb.assign(pixels * 3, 0.0f);
  std::vector<std::uint8_t> rendered(pixels, 0);
  const float d = static_cast<float>(samples);
  for (const PixelRect& t : done_) {
    for (int y = t.y0; y < t.y1; ++y) {
      const std::size_t row = static_cast<std::size_t>(y) * static_cast<std::size_t>(width_);
      for (int x = t.x0; x < t.x1; ++x) {
        const std::size_t i = row + static_cast<std::size_t>(x);
        for (int c = 0; c < 3; ++c) mean.rgb[i * 3 + c] = samples == 1 ? sum.rgb[i * 3 + c] : sum.rgb[i * 3 + c] / d;
        rendered[i] = 1;
      }
    }
  }
  publish_(std::move(mean), std::move(rendered), 1, samples, true);
}

}  // namespace rt::server
