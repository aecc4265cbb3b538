#pragma once
// The preview PNG of a job while it renders (issue 12): the mean of the
// samples so far, tone-mapped as the final image is, with the pixels no
// tile has reached yet transparent.

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "api/http/job_service.h"
#include "core/image/image.h"
#include "core/render/renderer.h"
#include "core/scene/scene.h"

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

// A job's persistent buffer of partial previews (server/jobs/preview_maker.h):
// the mean radiance of every tile the first pass has finished, written once
// per tile by the render thread that finished it, never again. A partial
// preview names the tiles done when it was made and reads only those, so
// it shares the buffer with the tiles still being written.
struct PartialBuffer {
  HdrImage mean;
};

// What a preview's PNG is made from: a mean image of its own (a finished
// pass), or the listed tiles of the job's partial buffer (the rest
// transparent).
struct PreviewPixels {
  HdrImage mean;
  std::shared_ptr<const PartialBuffer> partial;
  std::vector<PixelRect> tiles;
};

// One preview as the render left it, encoded to PNG only when a client
// first asks for it (a preview nobody looks at costs no tone map and no PNG
// encode; a partial one not even a copy).
class PreviewSnapshot {
 public:
  PreviewSnapshot(PreviewPixels pixels, Integrator integrator, api::Preview info)
      : pixels_(std::move(pixels)), integrator_(integrator), info_(std::move(info)) {}
  // A preview that is already a PNG (the final image once the job succeeded).
  explicit PreviewSnapshot(api::Preview encoded) : info_(std::move(encoded)) {
    encoded_ = std::make_shared<const api::Preview>(info_);
  }

  [[nodiscard]] const api::Preview& info() const { return info_; }
  // Thread-safe; the first caller encodes.
  [[nodiscard]] std::shared_ptr<const api::Preview> encoded();

 private:
  PreviewPixels pixels_;
  Integrator integrator_ = Integrator::whitted;
  api::Preview info_;
  std::mutex mu_;
  std::shared_ptr<const api::Preview> encoded_;
};

}  // namespace rt::server
