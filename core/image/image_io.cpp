#include "core/image/image_io.h"

#include <algorithm>
#include <array>
#include <bit>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>
#include <vector>

#include <libdeflate.h>
#include <stb_image.h>

#include "core/image/huge_pages.h"
#include "core/image/png_filter.h"

namespace rt {

std::optional<ImageFormat> image_format_from_name(std::string_view name) {
  if (name == "png") return ImageFormat::png;
  if (name == "ppm") return ImageFormat::ppm;
  if (name == "pfm") return ImageFormat::pfm;
  if (name == "f32") return ImageFormat::f32;
  return std::nullopt;
}

std::string_view image_format_name(ImageFormat f) {
  switch (f) {
    case ImageFormat::png: return "png";
    case ImageFormat::ppm: return "ppm";
    case ImageFormat::pfm: return "pfm";
    case ImageFormat::f32: return "f32";
  }
  return "png";
}

std::string_view image_format_mime(ImageFormat f) {
  switch (f) {
    case ImageFormat::png: return "image/png";
    case ImageFormat::ppm: return "image/x-portable-pixmap";
    case ImageFormat::pfm: return "image/x-portable-floatmap";
    case ImageFormat::f32: return "application/octet-stream";
  }
  return "application/octet-stream";
}

namespace {

void put_be32(std::string& out, std::uint32_t v) {
  const char b[4] = {static_cast<char>(v >> 24), static_cast<char>(v >> 16),
                     static_cast<char>(v >> 8), static_cast<char>(v)};
  out.append(b, 4);
}

void put_chunk(std::string& out, const char type[4], const void* data, std::size_t len) {
  put_be32(out, static_cast<std::uint32_t>(len));
  const std::size_t start = out.size();
  out.append(type, 4);
  out.append(static_cast<const char*>(data), len);
  const std::uint32_t crc =
      libdeflate_crc32(0, out.data() + start, len + 4);
  put_be32(out, crc);
}

struct CompressorDeleter {
  void operator()(libdeflate_compressor* c) const { libdeflate_free_compressor(c); }
};

}  // namespace

std::string encode_png(const Image8& img) {
  const auto width = static_cast<std::size_t>(img.width), height = static_cast<std::size_t>(img.height);
  // Filtered scanlines: one filter byte, then the row; 6 MB at 1920x1080.
  // Not zeroed (every byte is written), and with the compressed stream's
  // buffer from core/image/frame_pool.h: the pages of the last encode of that
  // size, where fresh ones cost a third of the encode to fault in (measured:
  // 21.6 ms for encode_png against 13.8 ms for its filter and deflate).
  const std::size_t raw_size = (width * 3 + 1) * height;
  std::vector<std::uint8_t, DefaultInitAllocator<std::uint8_t>> raw(raw_size);
  advise_huge_pages(raw.data(), raw_size);
  png_filter_rows(img.rgb.data(), width, height, raw.data());

  // One compressor per thread, kept: allocating one is ~0.5 MB of tables.
  thread_local const std::unique_ptr<libdeflate_compressor, CompressorDeleter> comp(libdeflate_alloc_compressor(3));
  if (comp == nullptr) throw std::bad_alloc();
  // The bound is about the input's size; only the pages the output reaches are touched.
  const std::size_t bound = libdeflate_zlib_compress_bound(comp.get(), raw_size);
  std::vector<char, DefaultInitAllocator<char>> z(bound);
  const std::size_t zlen = libdeflate_zlib_compress(comp.get(), raw.data(), raw_size, z.data(), bound);

  std::string png;
  png.reserve(zlen + 64);
  png.append("\x89PNG\r\n\x1a\n", 8);
  std::array<std::uint8_t, 13> ihdr{};
  const auto w = static_cast<std::uint32_t>(img.width), h = static_cast<std::uint32_t>(img.height);
  for (int i = 0; i < 4; ++i) {
    ihdr[i] = static_cast<std::uint8_t>(w >> (24 - 8 * i));
    ihdr[4 + i] = static_cast<std::uint8_t>(h >> (24 - 8 * i));
  }
  ihdr[8] = 8;  // bit depth
  ihdr[9] = 2;  // colour type RGB
  put_chunk(png, "IHDR", ihdr.data(), ihdr.size());
  put_chunk(png, "IDAT", z.data(), zlen);
  put_chunk(png, "IEND", nullptr, 0);
  return png;
}

std::string encode_ppm(const Image8& img) {
  std::string out = "P6\n" + std::to_string(img.width) + " " + std::to_string(img.height) + "\n255\n";
  out.append(reinterpret_cast<const char*>(img.rgb.data()), img.rgb.size());
  return out;
}

namespace {
void append_le_floats(std::string& out, const float* v, std::size_t n) {
  static_assert(std::endian::native == std::endian::little, "big-endian hosts need a byte swap here");
  out.append(reinterpret_cast<const char*>(v), n * sizeof(float));
}
}  // namespace

std::string encode_pfm(const HdrImage& img) {
  std::string out = "PF\n" + std::to_string(img.width) + " " + std::to_string(img.height) + "\n-1.0\n";
  const std::size_t row = static_cast<std::size_t>(img.width) * 3;
  out.reserve(out.size() + img.rgb.size() * sizeof(float));
  for (int y = img.height - 1; y >= 0; --y) append_le_floats(out, img.rgb.data() + y * row, row);
  return out;
}

std::string encode_f32(const HdrImage& img) {
  std::string out;
  append_le_floats(out, img.rgb.data(), img.rgb.size());
  return out;
}

namespace {

// Binary PPM (P6, maxval <= 255) read by hand: stb_image accepts a body
// shorter than its header promises and fills the rest with whatever memory held.
DecodeResult decode_p6(std::string_view b, std::int64_t max_pixels) {
  DecodeResult r;
  std::size_t pos = 2;
  auto skip_space = [&] {
    while (pos < b.size()) {
      if (b[pos] == '#') {
        while (pos < b.size() && b[pos] != '\n') ++pos;
      } else if (b[pos] == ' ' || b[pos] == '\t' || b[pos] == '\r' || b[pos] == '\n') {
        ++pos;
      } else {
        break;
      }
    }
  };
  auto number = [&]() -> std::int64_t {
    skip_space();
    std::int64_t v = 0;
    std::size_t digits = 0;
    while (pos < b.size() && b[pos] >= '0' && b[pos] <= '9' && digits < 10) {
      v = v * 10 + (b[pos++] - '0');
      ++digits;
    }
    return digits == 0 ? -1 : v;
  };
  const std::int64_t w = number(), h = number(), maxval = number();
  if (w <= 0 || h <= 0 || maxval <= 0 || pos >= b.size()) {
    r.error = "malformed PPM header";
    return r;
  }
  if (maxval > 255) {
    r.error = "PPM with maxval " + std::to_string(maxval) + " (only 8-bit PPM is supported)";
    return r;
  }
  if (w > max_pixels / h) {  // w * h > max_pixels; each side may have 10 digits, the product would overflow
    r.error = "image of " + std::to_string(w) + "x" + std::to_string(h) + " exceeds the limit of " +
              std::to_string(max_pixels) + " pixels";
    return r;
  }
  ++pos;  // the single whitespace byte after maxval
  const std::size_t need = static_cast<std::size_t>(w * h * 3);
  if (b.size() - pos < need) {
    r.error = "PPM body has " + std::to_string(b.size() - pos) + " bytes, its header needs " + std::to_string(need);
    return r;
  }
  Image8 img;
  img.width = static_cast<int>(w);
  img.height = static_cast<int>(h);
  img.rgb.resize(need);
  const auto* src = reinterpret_cast<const std::uint8_t*>(b.data() + pos);
  if (maxval == 255) {
    std::memcpy(img.rgb.data(), src, need);
  } else {
    for (std::size_t i = 0; i < need; ++i) {
      img.rgb[i] = static_cast<std::uint8_t>(std::min<int>(255, (src[i] * 255 + static_cast<int>(maxval) / 2) / static_cast<int>(maxval)));
    }
  }
  r.image = std::move(img);
  return r;
}

}  // namespace

DecodeResult decode_image(std::string_view bytes, std::int64_t max_pixels) {
  DecodeResult r;
  if (bytes.size() > static_cast<std::size_t>(std::numeric_limits<int>::max())) {
    r.error = "image too large";
    return r;
  }
  const auto* data = reinterpret_cast<const stbi_uc*>(bytes.data());
  const int len = static_cast<int>(bytes.size());
  const bool is_png = bytes.size() >= 8 && std::memcmp(bytes.data(), "\x89PNG\r\n\x1a\n", 8) == 0;
  const bool is_ppm = bytes.size() >= 2 && bytes[0] == 'P' && bytes[1] == '6';
  if (is_ppm) return decode_p6(bytes, max_pixels);
  if (!is_png) {
    r.error = "not a PNG or binary PPM (P6) image";
    return r;
  }
  const auto be32 = [&](std::size_t at) {
    std::int64_t v = 0;
    for (std::size_t i = 0; i < 4; ++i) v = v << 8 | static_cast<std::uint8_t>(bytes[at + i]);
    return v;
  };
  // IHDR's size first: stb_image refuses some huge sizes itself ("too
  // large"), which would read as a broken image (400) rather than as one
  // over the limit (413).
  if (bytes.size() >= 24 && std::memcmp(bytes.data() + 12, "IHDR", 4) == 0) {
    const std::int64_t iw = be32(16), ih = be32(20);
    if (iw > 0 && ih > 0 && iw > max_pixels / ih) {  // iw * ih > max_pixels, without overflow
      r.error = "image of " + std::to_string(iw) + "x" + std::to_string(ih) + " exceeds the limit of " +
                std::to_string(max_pixels) + " pixels";
      return r;
    }
  }
  // Every chunk must fit in what was sent: stb_image 2.27 reserves an IDAT
  // chunk's claimed length before reading it, so 70 bytes claiming a 600 MB
  // chunk made it allocate 600 MB (found by tests/fuzz/decode_image.cpp).
  for (std::size_t pos = 8; pos + 8 <= bytes.size();) {
    const auto chunk = static_cast<std::size_t>(be32(pos));
    if (chunk > bytes.size() - pos - 8 || bytes.size() - pos - 8 - chunk < 4) {
      r.error = "a PNG chunk claims " + std::to_string(chunk) + " bytes, more than the image has";
      return r;
    }
    if (std::memcmp(bytes.data() + pos + 4, "IEND", 4) == 0) break;
    pos += 12 + chunk;
  }
  int w = 0, h = 0, comp = 0;
  if (stbi_info_from_memory(data, len, &w, &h, &comp) == 0) {
    r.error = std::string("cannot read the image header: ") + stbi_failure_reason();
    return r;
  }
  if (w <= 0 || h <= 0 || static_cast<std::int64_t>(w) * h > max_pixels) {
    r.error = "image of " + std::to_string(w) + "x" + std::to_string(h) + " exceeds the limit of " +
              std::to_string(max_pixels) + " pixels";
    return r;
  }
  stbi_uc* px = stbi_load_from_memory(data, len, &w, &h, &comp, 3);
  if (px == nullptr) {
    r.error = std::string("cannot decode the image: ") + stbi_failure_reason();
    return r;
  }
  Image8 img;
  img.width = w;
  img.height = h;
  img.rgb.assign(px, px + static_cast<std::size_t>(w) * h * 3);
  stbi_image_free(px);
  r.image = std::move(img);
  return r;
}

}  // namespace rt
