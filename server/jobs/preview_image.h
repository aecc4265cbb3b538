#pragma once
// The preview PNG of a job while it renders (issue 12): the mean of the
// samples so far, tone-mapped as the final image is, with the pixels no
// tile has reached yet transparent.

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "api/job_service.h"
#include "core/image.h"
#include "core/scene.h"

namespace rt::server {

// PNG of `mean` (linear radiance), tone-mapped for `integrator`. When
// `rendered` is not empty it holds one flag per pixel (row-major, non-zero =
// rendered) and the other pixels are transparent.
//
// Transparency travels as a tRNS chunk naming one RGB key colour (PNG colour
// type 2), so the RGB encoder serves both: a rendered pixel that happens to
// be the key colour is nudged by one step of blue, visible to no one.
[[nodiscard]] std::string encode_preview_png(const HdrImage& mean, Integrator integrator,
                                             const std::vector<std::uint8_t>& rendered);
// The same from the 8-bit image (e.g. the 8-bit tiles of the Redis queue).
[[nodiscard]] std::string encode_preview_png(Image8 img, const std::vector<std::uint8_t>& rendered);

// One preview as the render left it: the mean so far, copied out of the
// render, and encoded to PNG only when a client first asks for it (a pass
// nobody looks at costs a copy, not a tone map and a PNG encode).
class PreviewSnapshot {
 public:
  PreviewSnapshot(HdrImage mean, std::vector<std::uint8_t> rendered, Integrator integrator, api::Preview info)
      : mean_(std::move(mean)), rendered_(std::move(rendered)), integrator_(integrator), info_(std::move(info)) {}
  // A preview that is already a PNG (the final image once the job succeeded).
  explicit PreviewSnapshot(api::Preview encoded) : info_(std::move(encoded)) {
    encoded_ = std::make_shared<const api::Preview>(info_);
  }

  [[nodiscard]] const api::Preview& info() const { return info_; }
  // Thread-safe; the first caller encodes.
  [[nodiscard]] std::shared_ptr<const api::Preview> encoded();

 private:
  HdrImage mean_;
  std::vector<std::uint8_t> rendered_;
  Integrator integrator_ = Integrator::whitted;
  api::Preview info_;
  std::mutex mu_;
  std::shared_ptr<const api::Preview> encoded_;
};

}  // namespace rt::server
