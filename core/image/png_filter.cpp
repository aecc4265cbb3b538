#include "core/image/png_filter.h"

#include <emmintrin.h>

#include <algorithm>

namespace rt {
namespace {

// |int8(d)| of a byte difference d, as the unsigned byte min(d, -d) (0x80 gives 128).
std::uint8_t signed_magnitude(std::uint8_t d) { return std::min(d, static_cast<std::uint8_t>(-d)); }

// Sum over i < n of |int8(a[i] - b[i])|, 16 bytes at a time (SSE2, the
// x86-64 baseline): the magnitudes by unsigned min, summed by psadbw.
std::uint64_t residual_cost(const std::uint8_t* a, const std::uint8_t* b, std::size_t n) {
  const __m128i zero = _mm_setzero_si128();
  __m128i acc = zero;
  std::size_t i = 0;
  for (; i + 16 <= n; i += 16) {
    const __m128i d = _mm_sub_epi8(_mm_loadu_si128(reinterpret_cast<const __m128i*>(a + i)),
                                   _mm_loadu_si128(reinterpret_cast<const __m128i*>(b + i)));
    acc = _mm_add_epi64(acc, _mm_sad_epu8(_mm_min_epu8(d, _mm_sub_epi8(zero, d)), zero));
  }
  std::uint64_t sum = static_cast<std::uint64_t>(_mm_cvtsi128_si64(acc)) +
                      static_cast<std::uint64_t>(_mm_cvtsi128_si64(_mm_unpackhi_epi64(acc, acc)));
  for (; i < n; ++i) sum += signed_magnitude(static_cast<std::uint8_t>(a[i] - b[i]));
  return sum;
}

}  // namespace

void png_filter_rows(const std::uint8_t* rgb, std::size_t width, std::size_t height, std::uint8_t* out) {
  const std::size_t stride = width * 3;
  const std::size_t lead = std::min<std::size_t>(3, stride);  // Sub's bytes with no left neighbour
  for (std::size_t y = 0; y < height; ++y) {
    const std::uint8_t* row = rgb + y * stride;
    std::uint8_t* o = out + y * (stride + 1);
    bool up = false;
    if (y > 0) {
      std::uint64_t sub_cost = 0;
      for (std::size_t i = 0; i < lead; ++i) sub_cost += signed_magnitude(row[i]);
      sub_cost += residual_cost(row + lead, row, stride - lead);
      up = residual_cost(row, row - stride, stride) < sub_cost;
    }
    o[0] = up ? 2 : 1;
    std::uint8_t* r = o + 1;
    if (up) {
      const std::uint8_t* prev = row - stride;
      for (std::size_t i = 0; i < stride; ++i) r[i] = static_cast<std::uint8_t>(row[i] - prev[i]);
    } else {
      for (std::size_t i = 0; i < lead; ++i) r[i] = row[i];
      for (std::size_t i = lead; i < stride; ++i) r[i] = static_cast<std::uint8_t>(row[i] - row[i - 3]);
    }
  }
}

}  // namespace rt
