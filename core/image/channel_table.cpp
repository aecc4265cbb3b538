#include "core/image/channel_table.h"

namespace rt {

ChannelTable::ChannelTable(ToneMap tone_map) : tone_map_(tone_map) {
  const auto byte_at = [tone_map](std::uint32_t u) {
    return static_cast<int>(encode_channel(std::bit_cast<float>(u), tone_map));
  };
  bool exact = true;
  first_[0] = fuzzy_[0] = 0;
  for (std::size_t k = 1; k <= 255; ++k) {
    const int want = static_cast<int>(k);
    // A crossing: bisect [0, kEnd) for a pattern of byte >= k whose
    // predecessor's is < k (kEnd: none below kEnd reaches k).
    std::uint32_t lo = 0, hi = kEnd;
    while (lo < hi) {
      const std::uint32_t mid = lo + (hi - lo) / 2;
      if (byte_at(mid) >= want) {
        hi = mid;
      } else {
        lo = mid + 1;
      }
    }
    if (lo == kEnd) {
      first_[k] = fuzzy_[k] = kNever;
      continue;
    }
    // The zone around it: from the first pattern of byte >= k to the one
    // after the last of byte < k, scanning out from the crossing until
    // kCleanRun patterns in a row are on their side of the step.
    std::uint32_t begin = lo, end = lo;
    for (std::uint32_t u = lo, run = 0; u > 0 && run < kCleanRun;) {
      --u;
      if (byte_at(u) >= want) {
        begin = u;
        run = 0;
      } else {
        ++run;
      }
    }
    for (std::uint32_t u = lo, run = 0; u + 1 < kEnd && run < kCleanRun;) {
      ++u;
      if (byte_at(u) < want) {
        end = u + 1;
        run = 0;
      } else {
        ++run;
      }
    }
    fuzzy_[k] = begin;
    first_[k] = end;
  }
  first_[256] = first_[257] = fuzzy_[256] = fuzzy_[257] = kNever;
  // Zones in order, so that "inside the next step's zone" covers every zone above.
  for (std::size_t k = 1; k <= 255; ++k) {
    if (first_[k] < first_[k - 1] || fuzzy_[k] < fuzzy_[k - 1]) exact = false;
  }

  // Each bucket's step count at its start; no bucket may hold more steps
  // than the lookup reads, and nothing below kLow may step.
  const auto steps_at_or_below = [this](std::uint32_t u) {
    return static_cast<int>(std::upper_bound(first_.begin() + 1, first_.begin() + 256, u) - (first_.begin() + 1));
  };
  const int below = steps_at_or_below(kLow);
  if (below != steps_at_or_below(0) || fuzzy_[static_cast<std::size_t>(below) + 1] <= kLow ||
      byte_at(0) != below) {
    exact = false;
  }
  for (std::size_t b = 0; b < bucket_start_.size(); ++b) {
    const std::uint32_t start = kLow + (static_cast<std::uint32_t>(b) << kShift);
    const std::uint32_t last = start + ((std::uint32_t{1} << kShift) - 1);
    const int steps = steps_at_or_below(start);
    bucket_start_[b] = static_cast<std::uint8_t>(steps);
    if (steps_at_or_below(last) > steps + kStepsPerBucket) exact = false;
  }
  exact_only_ = !exact;
}

const ChannelTable& ChannelTable::of(ToneMap tone_map) {
  if (tone_map == ToneMap::clamp) {
    static const ChannelTable clamp(ToneMap::clamp);
    return clamp;
  }
  static const ChannelTable aces_gamma(ToneMap::aces_gamma);
  return aces_gamma;
}

const ChannelTable& ChannelTable::of(Integrator integrator) { return of(traits(integrator).tone_map); }

void ChannelTable::encode(const float* in, std::size_t n, std::uint8_t* out) const {
  for (std::size_t i = 0; i < n; ++i) out[i] = (*this)(in[i]);
}

}  // namespace rt
