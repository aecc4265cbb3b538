#pragma once
// Image encodings of the render results, and the decoder for reference images.

#include <cstdint>
#include <optional>
#include <string>
#include <string_view>

#include "core/image/image.h"

namespace rt {

enum class ImageFormat : std::uint8_t { png, ppm, pfm, f32 };

[[nodiscard]] std::optional<ImageFormat> image_format_from_name(std::string_view name);
[[nodiscard]] std::string_view image_format_name(ImageFormat f);
[[nodiscard]] std::string_view image_format_mime(ImageFormat f);

// 8-bit RGB PNG; deflate by libdeflate at a fast level, with the Sub/Up filter
// chosen per row.
[[nodiscard]] std::string encode_png(const Image8& img);
// Binary PPM (P6), maxval 255.
[[nodiscard]] std::string encode_ppm(const Image8& img);
// PFM ("PF", scale -1 = little-endian), rows bottom to top.
[[nodiscard]] std::string encode_pfm(const HdrImage& img);
// Raw little-endian float32 RGB, rows top to bottom, no header.
[[nodiscard]] std::string encode_f32(const HdrImage& img);

struct DecodeResult {
  std::optional<Image8> image;
  std::string error;  // why decoding failed
};

// PNG or PPM (P3/P6) to 8-bit RGB. Dimensions are read from the header and
// checked against max_pixels before any pixel memory is allocated.
[[nodiscard]] DecodeResult decode_image(std::string_view bytes, std::int64_t max_pixels);

}  // namespace rt
