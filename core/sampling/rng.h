#pragma once
// A counter-based random number generator (SCENE.md §8): every number is a
// hash of (seed, pixel, sample index, dimension), so a render's random
// numbers do not depend on which thread, tile or worker draws them, nor in
// what order. The mixer is the splitmix64 finaliser (a bijection on 64
// bits with full avalanche); a stream's d-th number hashes its key with d.
// No state beyond the key and a dimension counter: cheap to make per sample.

#include <cstdint>

namespace rt {

[[nodiscard]] constexpr std::uint64_t mix64(std::uint64_t z) {
  z ^= z >> 30;
  z *= 0xbf58476d1ce4e5b9ULL;
  z ^= z >> 27;
  z *= 0x94d049bb133111ebULL;
  z ^= z >> 31;
  return z;
}

// The numbers of one pixel sample: dimension 0, 1, 2, ... in draw order
// (a caller that needs a fixed dimension per bounce seeks to it).
class CounterRng {
 public:
  constexpr CounterRng(std::uint64_t seed, std::uint32_t x, std::uint32_t y, std::uint32_t sample)
      : key_(mix64(mix64(seed + 0x9e3779b97f4a7c15ULL) ^ ((std::uint64_t{x} << 32) | y)) ^
             mix64(std::uint64_t{sample} + 0x632be59bd9b4e019ULL)) {}

  constexpr void seek(std::uint32_t dimension) { dim_ = dimension; }
  [[nodiscard]] constexpr std::uint32_t dimension() const { return dim_; }

  [[nodiscard]] constexpr std::uint32_t next_u32() {
    return static_cast<std::uint32_t>(mix64(key_ + 0x9e3779b97f4a7c15ULL * (std::uint64_t{dim_++} + 1)) >> 32);
  }
  // Uniform in [0, 1): 24 random bits, so 1.0f is never returned.
  [[nodiscard]] constexpr float uniform() { return static_cast<float>(next_u32() >> 8) * 0x1p-24f; }

 private:
  std::uint64_t key_;
  std::uint32_t dim_ = 0;
};

}  // namespace rt
