#include "server/jobs/preview_image.h"

#include <algorithm>
#include <array>
#include <cstddef>

#include "core/image/channel_table.h"
#include "core/image/image_io.h"

namespace rt::server {

namespace {

constexpr std::array<std::uint8_t, 3> kKey{255, 0, 255};  // the transparent colour

// CRC-32 of PNG chunks (ISO 3309 polynomial, reflected), bitwise: it runs
// over the ten bytes of one tRNS chunk.
std::uint32_t crc32(const std::uint8_t* p, std::size_t n) {
  std::uint32_t c = 0xffffffffu;
  for (std::size_t i = 0; i < n; ++i) {
    c ^= p[i];
    for (int k = 0; k < 8; ++k) c = (c >> 1) ^ (0xedb88320u & (0u - (c & 1u)));
  }
  return c ^ 0xffffffffu;
}

void put_be32(std::string& s, std::uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) s.push_back(static_cast<char>((v >> shift) & 0xff));
}

// The tRNS chunk of colour type 2: the key as three 16-bit samples.
std::string trns_chunk() {
  std::array<std::uint8_t, 10> body{'t', 'R', 'N', 'S', 0, kKey[0], 0, kKey[1], 0, kKey[2]};
  std::string c;
  put_be32(c, 6);
  c.append(reinterpret_cast<const char*>(body.data()), body.size());
  put_be32(c, crc32(body.data(), body.size()));
  return c;
}

}  // namespace

std::string encode_preview_png(const HdrImage& mean, Integrator integrator, const std::vector<std::uint8_t>& rendered) {
  return encode_preview_png(to_8bit(mean, integrator), rendered);
}

std::string encode_preview_png(Image8 img, const std::vector<std::uint8_t>& rendered) {
  const std::size_t pixels = static_cast<std::size_t>(img.width) * static_cast<std::size_t>(img.height);
  if (rendered.size() != pixels) return encode_png(img);
  for (std::size_t i = 0; i < pixels; ++i) {
    std::uint8_t* p = &img.rgb[i * 3];
    if (rendered[i] == 0) {
      p[0] = kKey[0];
      p[1] = kKey[1];
      p[2] = kKey[2];
    } else if (p[0] == kKey[0] && p[1] == kKey[1] && p[2] == kKey[2]) {
      p[2] = kKey[2] - 1;
    }
  }
  std::string png = encode_png(img);
  // tRNS goes after IHDR (8 signature bytes + 25 of IHDR) and before IDAT.
  constexpr std::size_t kAfterIhdr = 8 + 4 + 4 + 13 + 4;
  if (png.size() > kAfterIhdr && png.compare(12, 4, "IHDR") == 0) png.insert(kAfterIhdr, trns_chunk());
  return png;
}

namespace {

// The listed tiles of a partial buffer as 8-bit pixels and their flags.
std::string encode_partial(const PartialBuffer& buf, const std::vector<PixelRect>& tiles, Integrator integrator) {
  const HdrImage& m = buf.mean;
  Image8 img;
  img.width = m.width;
  img.height = m.height;
  const std::size_t pixels = static_cast<std::size_t>(m.width) * static_cast<std::size_t>(m.height);
  img.rgb.assign(pixels * 3, 0);
  std::vector<std::uint8_t> rendered(pixels, 0);
  const ChannelTable& table = ChannelTable::of(integrator);
  for (const PixelRect& t : tiles) {
    for (int y = t.y0; y < t.y1; ++y) {
      const std::size_t first = static_cast<std::size_t>(y) * static_cast<std::size_t>(m.width) + t.x0;
      const std::size_t n = static_cast<std::size_t>(t.x1 - t.x0);
      table.encode(&m.rgb[first * 3], n * 3, &img.rgb[first * 3]);
      std::fill_n(rendered.begin() + static_cast<std::ptrdiff_t>(first), n, std::uint8_t{1});
    }
  }
  return encode_preview_png(std::move(img), rendered);
}

}  // namespace

std::shared_ptr<const api::Preview> PreviewSnapshot::encoded() {
  std::lock_guard lock(mu_);
  if (!encoded_) {
    api::Preview p = info_;
    p.png = std::make_shared<const std::string>(
        pixels_.partial ? encode_partial(*pixels_.partial, pixels_.tiles, integrator_)
                        : encode_preview_png(pixels_.mean, integrator_, {}));
    encoded_ = std::make_shared<const api::Preview>(std::move(p));
    pixels_ = PreviewPixels{};  // the PNG is all that is asked for from now on
  }
  return encoded_;
}

}  // namespace rt::server
