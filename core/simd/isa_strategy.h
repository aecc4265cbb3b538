#pragma once
// Which instruction set a World's queries run their packets on: SSE (4 rays
// a packet), AVX2 (8, and the analytic tree walked 8 rays at a time) or
// AVX-512 (16). Chosen once when the World is built, from what the CPU runs
// and what the caller allows; the parts of the World (AnalyticObjects,
// TriangleInstances) each keep a copy (one byte) and read it where a batch
// picks its packet width, the only place the choice is made.

#include <cstdint>

namespace rt {

class IsaStrategy {
 public:
  enum class Isa : std::uint8_t { sse, avx2, avx512 };

  // The widest instruction set this CPU runs, no wider than `cap`. AVX-512
  // means AVX2 too (a batch's tail of 8 or fewer rays goes to the 8-wide
  // packets), and its F and DQ subsets (lanes::avx512_available).
  [[nodiscard]] static IsaStrategy widest(Isa cap);

  constexpr IsaStrategy() = default;
  explicit constexpr IsaStrategy(Isa isa) : isa_(isa) {}

  [[nodiscard]] constexpr Isa isa() const { return isa_; }
  // 8-wide packets (core/simd/world_avx2.cpp).
  [[nodiscard]] constexpr bool avx2() const { return isa_ != Isa::sse; }
  // 16-wide packets (core/simd/world_avx512.cpp); implies avx2().
  [[nodiscard]] constexpr bool avx512() const { return isa_ == Isa::avx512; }
  // Rays a packet at the widest: 16, 8 or 4.
  [[nodiscard]] constexpr int width() const { return avx512() ? 16 : avx2() ? 8 : 4; }

 private:
  Isa isa_ = Isa::sse;
};

}  // namespace rt
