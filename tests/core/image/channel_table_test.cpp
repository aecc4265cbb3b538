// ChannelTable (the table lookup to_8bit uses) gives encode_channel's byte
// for every float it is asked about: every pattern near every step (where
// the float arithmetic wobbles), the edges of the table, special values, and
// random patterns over all 2^32 and over the range where the bytes change.
// (All 2^32 floats were checked once offline, see docs/PERFORMANCE.md; that
// takes minutes, so the test samples.)

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "core/image/channel_table.h"
#include "core/image/image.h"
#include "core/integrators/integrator_name.h"

namespace rt::test {
namespace {

constexpr Integrator kIntegrators[] = {Integrator::whitted, Integrator::flat, Integrator::path};

// Counts mismatches of the table against encode_channel over patterns
// [from, to], and remembers the first.
struct Mismatches {
  std::uint64_t count = 0;
  std::uint32_t first = 0;
  void check(const ChannelTable& table, Integrator integrator, std::uint32_t u) {
    const float v = std::bit_cast<float>(u);
    if (table(v) != encode_channel(v, integrator) && count++ == 0) first = u;
  }
};

::testing::AssertionResult none(const Mismatches& m, Integrator integrator) {
  if (m.count == 0) return ::testing::AssertionSuccess();
  const float v = std::bit_cast<float>(m.first);
  char hex[16];
  std::snprintf(hex, sizeof hex, "0x%08x", m.first);
  return ::testing::AssertionFailure() << m.count << " patterns differ for " << integrator_name(integrator)
                                       << ", the first " << hex << " (" << v
                                       << "): table " << int{ChannelTable::of(integrator)(v)} << ", encode_channel "
                                       << int{encode_channel(v, integrator)};
}

TEST(ChannelTable, builds_its_fast_path) {
  for (const Integrator integrator : kIntegrators) {
    EXPECT_FALSE(ChannelTable::of(integrator).exact_only()) << integrator_name(integrator);
  }
}

TEST(ChannelTable, every_pattern_near_every_step) {
  // 4096 patterns either side of each step's zone: far beyond the widest
  // zone (77 patterns) and the scan that found it (256 clean in a row).
  constexpr std::uint32_t kAround = 4096;
  for (const Integrator integrator : kIntegrators) {
    const ChannelTable& table = ChannelTable::of(integrator);
    Mismatches m;
    int steps = 0;
    for (int k = 1; k <= 255; ++k) {
      const std::uint32_t begin = table.zone_begin(k), end = table.zone_end(k);
      if (end == ChannelTable::kNever) continue;
      ++steps;
      EXPECT_LE(begin, end) << "step " << k;
      EXPECT_LE(end - begin, ChannelTable::kCleanRun / 2) << "step " << k << ": a zone this wide may hide gaps";
      const std::uint32_t from = begin > kAround ? begin - kAround : 0;
      const std::uint32_t to = end + kAround;  // end < kEnd: no overflow
      for (std::uint32_t u = from; u <= to; ++u) m.check(table, integrator, u);
    }
    EXPECT_EQ(steps, 255) << integrator_name(integrator) << ": every byte is reached below 2^16";
    EXPECT_TRUE(none(m, integrator));
  }
}

TEST(ChannelTable, edges_and_special_values) {
  const float inf = std::numeric_limits<float>::infinity();
  const float specials[] = {0.0f, -0.0f, std::numeric_limits<float>::denorm_min(),
                            std::numeric_limits<float>::min(), 0x1p-20f, std::nextafter(0x1p-20f, 0.0f),
                            65536.0f, std::nextafter(65536.0f, 0.0f), 1.0f, 0.5f, 1000.0f,
                            std::numeric_limits<float>::max(), inf, -inf, std::nanf(""), -std::nanf(""),
                            -1.0f, -0.005f, -1e30f, 1e19f, 2e19f};
  for (const Integrator integrator : kIntegrators) {
    const ChannelTable& table = ChannelTable::of(integrator);
    for (const float v : specials) {
      EXPECT_EQ(table(v), encode_channel(v, integrator)) << integrator_name(integrator) << " at " << v;
    }
    // Every bucket's first and last pattern.
    Mismatches m;
    for (std::uint32_t u = ChannelTable::kLow; u < ChannelTable::kEnd; u += std::uint32_t{1} << ChannelTable::kShift) {
      m.check(table, integrator, u);
      m.check(table, integrator, u - 1);
    }
    EXPECT_TRUE(none(m, integrator));
  }
}

TEST(ChannelTable, random_patterns) {
  std::mt19937 gen(20261215);
  std::uniform_int_distribution<std::uint32_t> any;
  // Where the bytes change: 2^-18 (Whitted's first step is at 5e-6) to 8
  // (its last at 6.4; flat's are all in [0.002, 1]).
  std::uniform_int_distribution<std::uint32_t> changing(0x36800000u, 0x41000000u);
  for (const Integrator integrator : kIntegrators) {
    const ChannelTable& table = ChannelTable::of(integrator);
    Mismatches m;
    for (int i = 0; i < (1 << 21); ++i) {
      m.check(table, integrator, any(gen));
      m.check(table, integrator, changing(gen));
    }
    EXPECT_TRUE(none(m, integrator));
  }
}

TEST(ChannelTable, to_8bit_is_encode_channel_per_channel) {
  std::mt19937 gen(7);
  std::uniform_real_distribution<float> radiance(0.0f, 4.0f);
  HdrImage hdr;
  hdr.width = 37;
  hdr.height = 11;
  hdr.rgb.resize(static_cast<std::size_t>(hdr.width) * hdr.height * 3);
  for (float& v : hdr.rgb) v = radiance(gen);
  hdr.rgb[5] = std::nanf("");
  hdr.rgb[6] = -1.0f;
  hdr.rgb[7] = 1e20f;
  for (const Integrator integrator : kIntegrators) {
    const Image8 out = to_8bit(hdr, integrator);
    ASSERT_EQ(out.rgb.size(), hdr.rgb.size());
    for (std::size_t i = 0; i < hdr.rgb.size(); ++i) {
      ASSERT_EQ(out.rgb[i], encode_channel(hdr.rgb[i], integrator)) << integrator_name(integrator) << " channel " << i;
    }
  }
}

}  // namespace
}  // namespace rt::test
