#include "core/simd/isa_strategy.h"

#include "core/simd/lanes.h"

namespace rt {

bool lanes::avx2_available() { return __builtin_cpu_supports("avx2") != 0; }
bool lanes::avx512_available() {
  return __builtin_cpu_supports("avx512f") != 0 && __builtin_cpu_supports("avx512dq") != 0;
}

IsaStrategy IsaStrategy::widest(Isa cap) {
  if (cap == Isa::sse || !lanes::avx2_available()) return IsaStrategy{Isa::sse};
  if (cap == Isa::avx512 && lanes::avx512_available()) return IsaStrategy{Isa::avx512};
  return IsaStrategy{Isa::avx2};
}

}  // namespace rt
