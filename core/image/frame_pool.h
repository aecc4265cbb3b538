#pragma once
// Large buffers (framebuffers, 8-bit images) kept after they are freed, for
// the next render of the same size to reuse. A fresh 1920x1080 framebuffer
// is 25 MB of pages the kernel maps and zeroes on first touch: in this VM
// that was ~8 % of a practice2 frame's CPU time, paid again by every render
// of a bench loop or a server's job stream. A block released here keeps its
// pages mapped and is handed out again as it is (not zeroed: the buffers
// that use it write every element before reading it).
//
// Only blocks of at least kMinBytes come from the pool; smaller ones are
// plain operator new. Blocks are 2 MiB-aligned and advised for transparent
// huge pages. At most kMaxCachedBytes (and kMaxBlocks blocks) are kept; a
// release beyond that frees the oldest. acquire/release take a mutex: they
// are called when a buffer is allocated or freed, never per pixel.

#include <cstddef>

namespace rt::frame_pool {

inline constexpr std::size_t kMinBytes = std::size_t{1} << 20;
inline constexpr std::size_t kMaxCachedBytes = std::size_t{256} << 20;
inline constexpr int kMaxBlocks = 8;

// A block of at least `bytes` (>= kMinBytes), its contents unspecified.
// Throws std::bad_alloc when there is no memory.
[[nodiscard]] void* acquire(std::size_t bytes);
// Gives back a block acquire(bytes) returned, with the same `bytes`.
void release(void* block, std::size_t bytes) noexcept;

// Bytes held for reuse now (tests).
[[nodiscard]] std::size_t cached_bytes();
// Frees every cached block (tests; a server under memory pressure could too).
void trim();

}  // namespace rt::frame_pool
