#pragma once
// Asks for transparent huge pages under a large buffer before its first
// touch: a 1920x1080 framebuffer is 25 MB, ~6000 page faults in 4 KiB
// pages (each a trap and a page clear, slow in a VM) and a dozen in 2 MiB
// ones. Only the 2 MiB-aligned interior is advised; advice only (a kernel
// without THP, or with it off, just ignores it).

#include <sys/mman.h>

#include <cstddef>
#include <cstdint>

namespace rt {

inline void advise_huge_pages(const void* begin, std::size_t bytes) {
  constexpr std::uintptr_t kHugePage = std::uintptr_t{2} << 20;
  const auto b = reinterpret_cast<std::uintptr_t>(begin);
  const std::uintptr_t first = (b + kHugePage - 1) & ~(kHugePage - 1);
  const std::uintptr_t last = (b + bytes) & ~(kHugePage - 1);
  if (last > first) madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);
}

}  // namespace rt
