#pragma once
// Reading PFM (what rt-render --format pfm and image.pfm write), for
// comparing renders by their linear radiance or tone-mapping them again.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "core/image/image.h"

namespace rt {

struct HdrDecodeResult {
  std::optional<HdrImage> image;
  std::string error;  // why decoding failed
};

// Colour PFM ("PF"; the scale's sign gives the byte order: negative little-
// endian), rows bottom to top in the file, top to bottom in the image. The
// size is checked against max_pixels before any pixel memory is allocated,
// and the body must hold exactly width x height x 3 floats.
[[nodiscard]] HdrDecodeResult decode_pfm(std::string_view bytes, std::int64_t max_pixels);

}  // namespace rt
