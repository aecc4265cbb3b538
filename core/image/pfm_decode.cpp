#include "core/image/pfm_decode.h"

#include <charconv>
#include <cstring>

namespace rt {

namespace {

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\n'; }

// The next whitespace-separated header token; pos moves past it and the one
// whitespace byte after it (the last one before the pixels).
std::string_view token(std::string_view b, std::size_t& pos) {
  while (pos < b.size() && is_space(b[pos])) ++pos;
  const std::size_t start = pos;
  while (pos < b.size() && !is_space(b[pos])) ++pos;
  const std::string_view t = b.substr(start, pos - start);
  if (pos < b.size()) ++pos;
  return t;
}

}  // namespace

HdrDecodeResult decode_pfm(std::string_view b, std::int64_t max_pixels) {
  HdrDecodeResult r;
  std::size_t pos = 0;
  const std::string_view magic = token(b, pos);
  if (magic == "Pf") {
    r.error = "greyscale PFM (Pf) is not supported: only colour (PF)";
    return r;
  }
  if (magic != "PF") {
    r.error = "not a PFM file (no PF header)";
    return r;
  }
  std::int64_t w = 0, h = 0;
  double scale = 0.0;
  const std::string_view tw = token(b, pos), th = token(b, pos), ts = token(b, pos);
  const bool ok_w = std::from_chars(tw.data(), tw.data() + tw.size(), w).ptr == tw.data() + tw.size() && !tw.empty();
  const bool ok_h = std::from_chars(th.data(), th.data() + th.size(), h).ptr == th.data() + th.size() && !th.empty();
  const bool ok_s = std::from_chars(ts.data(), ts.data() + ts.size(), scale).ptr == ts.data() + ts.size() && !ts.empty();
  if (!ok_w || !ok_h || !ok_s || w <= 0 || h <= 0 || scale == 0.0) {
    r.error = "bad PFM header (width, height and a non-zero scale expected)";
    return r;
  }
  if (w > max_pixels || h > max_pixels || w * h > max_pixels) {
    r.error = "PFM of " + std::to_string(w) + "x" + std::to_string(h) + " exceeds the limit of " +
              std::to_string(max_pixels) + " pixels";
    return r;
  }
  const std::size_t floats = static_cast<std::size_t>(w * h * 3);
  if (b.size() - pos != floats * 4) {
    r.error = "PFM body is " + std::to_string(b.size() - pos) + " bytes, the header promises " +
              std::to_string(floats * 4);
    return r;
  }
  const bool little = scale < 0.0;
  HdrImage img;
  img.width = static_cast<int>(w);
  img.height = static_cast<int>(h);
  img.rgb.resize(floats);
  const std::size_t row = static_cast<std::size_t>(w) * 3;
  for (std::size_t y = 0; y < static_cast<std::size_t>(h); ++y) {
    const char* src = b.data() + pos + (static_cast<std::size_t>(h) - 1 - y) * row * 4;  // file rows: bottom first
    for (std::size_t i = 0; i < row; ++i) {
      unsigned char q[4];
      std::memcpy(q, src + i * 4, 4);
      const std::uint32_t u = little ? (std::uint32_t{q[0]} | std::uint32_t{q[1]} << 8 | std::uint32_t{q[2]} << 16 |
                                        std::uint32_t{q[3]} << 24)
                                     : (std::uint32_t{q[3]} | std::uint32_t{q[2]} << 8 | std::uint32_t{q[1]} << 16 |
                                        std::uint32_t{q[0]} << 24);
      float f;
      std::memcpy(&f, &u, 4);
      img.rgb[y * row + i] = f;
    }
  }
  r.image = std::move(img);
  return r;
}

}  // namespace rt
