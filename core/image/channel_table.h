#pragma once
// encode_channel() without its powf: the same byte for every float, by a
// table built from encode_channel itself.
//
// On [0, 65536) encode_channel steps up from byte to byte as its input
// grows (tone mapping, gamma, clamp and rounding all are non-decreasing),
// and for non-negative floats the order of the values is the order of
// their bit patterns. Only right at a step does the float arithmetic
// wobble: a few patterns on either side of it may give either byte (powf
// and the ACES division round). So for each byte k the table holds the
// "zone" of its step, [fuzzy_[k], first_[k]): below it every pattern's
// byte is < k, from first_[k] on every one's is >= k. The byte of a
// pattern outside every zone is then the number of steps at or below it,
// read from a bucket of 2^16 patterns (1/128 of an octave) that holds its
// count at the bucket's start, plus two compares (at most kStepsPerBucket
// steps lie inside one bucket: round(255 v) has up to 1.4 near 1, the
// Whitted curve under 0.5). A pattern inside a zone (one in ~10^6 of the
// floats near 1), negative, 65536 and up, infinite or NaN goes to
// encode_channel. Below 2^-20 (the first bucket's start) the byte is 0's.
//
// The zones are found by bisecting for a crossing and scanning out from it
// until kCleanRun patterns in a row lie on their side; that nothing beyond
// wobbles is checked by tests/core/image/channel_table_test.cpp (every
// float near every step, random floats everywhere) and was checked once
// for all 2^32 floats (docs/PERFORMANCE.md). If the build's own checks
// fail (zones out of order, a bucket with more steps than the lookup
// reads, a step below 2^-20), every channel goes to encode_channel.

#include <algorithm>
#include <array>
#include <bit>
#include <cstddef>
#include <cstdint>

#include "core/image/image.h"

namespace rt {

class ChannelTable {
 public:
  explicit ChannelTable(ToneMap tone_map);

  // One table per tone map, built on first use (thread-safe, ~1 ms); an
  // integrator's is its traits' tone map's.
  [[nodiscard]] static const ChannelTable& of(ToneMap tone_map);
  [[nodiscard]] static const ChannelTable& of(Integrator integrator);

  // encode_channel(v, tone_map) for the tone map the table was built for.
  [[nodiscard]] std::uint8_t operator()(float v) const {
    const auto u = std::bit_cast<std::uint32_t>(v);
    if (u >= kEnd || exact_only_) return encode_channel(v, tone_map_);
    const std::uint32_t base = bucket_start_[(std::max(u, kLow) - kLow) >> kShift];
    const std::uint32_t byte = base + (u >= first_[base + 1] ? 1u : 0u) + (u >= first_[base + 2] ? 1u : 0u);
    if (u >= fuzzy_[byte + 1]) return encode_channel(v, tone_map_);  // inside the next step's zone
    return static_cast<std::uint8_t>(byte);
  }

  // out[i] = (*this)(in[i]) for i < n.
  void encode(const float* in, std::size_t n, std::uint8_t* out) const;

  // The zone of byte k's step (k = 1..255), [zone_begin, zone_end); both
  // kNever when no pattern below kEnd reaches k. For the tests.
  [[nodiscard]] std::uint32_t zone_begin(int k) const { return fuzzy_[static_cast<std::size_t>(k)]; }
  [[nodiscard]] std::uint32_t zone_end(int k) const { return first_[static_cast<std::size_t>(k)]; }
  [[nodiscard]] bool exact_only() const { return exact_only_; }

  static constexpr std::uint32_t kLow = 0x35800000u;  // bit pattern of 2^-20: the first bucket's start
  static constexpr std::uint32_t kEnd = 0x47800000u;  // bit pattern of 2^16: the table covers [+0, 2^16)
  static constexpr std::uint32_t kNever = 0xffffffffu;
  static constexpr int kShift = 16;                   // a bucket is 2^16 patterns
  static constexpr int kStepsPerBucket = 2;
  // A step's zone ends where this many patterns in a row are on their side
  // of it: 4x the widest zone (61 patterns, Whitted's step to 255).
  static constexpr std::uint32_t kCleanRun = 256;

 private:
  ToneMap tone_map_;
  bool exact_only_ = false;
  // [0] = 0; [k], k = 1..255, as above; [256], [257] = kNever, so that the
  // lookup may read two past any byte.
  std::array<std::uint32_t, 258> first_{};
  std::array<std::uint32_t, 258> fuzzy_{};
  std::array<std::uint8_t, ((kEnd - kLow) >> kShift)> bucket_start_{};  // 4608 bytes
};

}  // namespace rt
