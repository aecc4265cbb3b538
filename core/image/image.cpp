#include "core/image/image.h"

#include <algorithm>
#include <cmath>

#include "core/image/channel_table.h"
#include "core/image/huge_pages.h"

namespace rt {

float aces(float x) {
  constexpr float a = 2.51f, b = 0.03f, c = 2.43f, d = 0.59f, e = 0.14f;
  return std::clamp((x * (a * x + b)) / (x * (c * x + d) + e), 0.0f, 1.0f);
}

std::uint8_t encode_channel(float v, ToneMap tone_map) {
  if (tone_map == ToneMap::aces_gamma) v = std::pow(aces(v), 1.0f / 2.2f);
  if (!(v > 0.0f)) v = 0.0f;  // also maps NaN to 0
  if (v > 1.0f) v = 1.0f;
  return static_cast<std::uint8_t>(std::lround(v * 255.0f));
}

std::uint8_t encode_channel(float v, Integrator integrator) { return encode_channel(v, traits(integrator).tone_map); }

Image8 to_8bit(const HdrImage& hdr, Integrator integrator) {
  Image8 out;
  out.width = hdr.width;
  out.height = hdr.height;
  out.rgb.reserve(hdr.rgb.size());
  advise_huge_pages(out.rgb.data(), hdr.rgb.size());
  out.rgb.resize(hdr.rgb.size());
  ChannelTable::of(integrator).encode(hdr.rgb.data(), hdr.rgb.size(), out.rgb.data());
  return out;
}

}  // namespace rt
