// libFuzzer target: the PNG / PPM reference-image decoder of the compare
// endpoint (stb_image behind a header check). A decoded image must be the
// size it says, within the pixel limit; anything else is an error string.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "core/image/image_io.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  // The server allows 4096 x 4096; a 1 M pixel limit keeps every input fast
  // and reaches the same code (the limit is checked from the header).
  constexpr std::int64_t kMaxPixels = 1 << 20;
  const rt::DecodeResult r = rt::decode_image(std::string_view(reinterpret_cast<const char*>(data), size), kMaxPixels);
  if (!r.image) {
    if (r.error.empty()) rt::fuzz::property_failed("no image and no error");
    return 0;
  }
  const rt::Image8& img = *r.image;
  if (img.width <= 0 || img.height <= 0 || static_cast<std::int64_t>(img.width) * img.height > kMaxPixels) {
    rt::fuzz::property_failed("an image outside the limit");
  }
  if (img.rgb.size() != static_cast<std::size_t>(img.width) * img.height * 3) rt::fuzz::property_failed("wrong pixel count");
  return 0;
}
