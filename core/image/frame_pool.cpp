#include "core/image/frame_pool.h"

#include <cstdlib>
#include <mutex>
#include <new>
#include <vector>

#include "core/image/huge_pages.h"

#if defined(__SANITIZE_ADDRESS__)
#include <sanitizer/asan_interface.h>
// A cached block is poisoned, so a read through a freed framebuffer is
// still the use-after-free ASan reports.
#define RT_POISON(p, n) ASAN_POISON_MEMORY_REGION((p), (n))
#define RT_UNPOISON(p, n) ASAN_UNPOISON_MEMORY_REGION((p), (n))
#else
#define RT_POISON(p, n) ((void)(p), (void)(n))
#define RT_UNPOISON(p, n) ((void)(p), (void)(n))
#endif

namespace rt::frame_pool {
namespace {

constexpr std::size_t kAlign = std::size_t{2} << 20;  // a huge page

// The size a request is rounded to: whole huge pages.
std::size_t rounded(std::size_t bytes) { return (bytes + kAlign - 1) & ~(kAlign - 1); }

struct Block {
  void* p;
  std::size_t bytes;  // rounded
};

struct Pool {
  Pool() { blocks.reserve(kMaxBlocks + 1); }  // so release never allocates
  std::mutex mu;
  std::vector<Block> blocks;  // oldest first; at most kMaxBlocks between calls
  std::size_t bytes = 0;      // their sum, at most kMaxCachedBytes between calls
};

Pool& pool() {
  // Never destroyed: a buffer in a static object may be freed after main.
  static Pool* p = new Pool;
  return *p;
}

}  // namespace

void* acquire(std::size_t bytes) {
  const std::size_t r = rounded(bytes);
  if (r < bytes) throw std::bad_alloc();
  {
    Pool& pl = pool();
    const std::lock_guard<std::mutex> lock(pl.mu);
    // The smallest cached block that fits and is at most twice the request
    // (a larger one would hold memory the request does not use), newest
    // first among equals.
    std::size_t best = pl.blocks.size();
    for (std::size_t i = pl.blocks.size(); i-- > 0;) {
      const Block& b = pl.blocks[i];
      if (b.bytes >= r && b.bytes / 2 <= r && (best == pl.blocks.size() || b.bytes < pl.blocks[best].bytes)) best = i;
    }
    if (best != pl.blocks.size()) {
      const Block b = pl.blocks[best];
      pl.blocks.erase(pl.blocks.begin() + static_cast<std::ptrdiff_t>(best));
      pl.bytes -= b.bytes;
      RT_UNPOISON(b.p, b.bytes);
      return b.p;
    }
  }
  void* p = std::aligned_alloc(kAlign, r);
  if (p == nullptr) throw std::bad_alloc();
  advise_huge_pages(p, r);
  return p;
}

void release(void* block, std::size_t bytes) noexcept {
  if (block == nullptr) return;
  const std::size_t r = rounded(bytes);
  if (r > kMaxCachedBytes) {
    std::free(block);
    return;
  }
  {
    Pool& pl = pool();
    const std::lock_guard<std::mutex> lock(pl.mu);
    pl.blocks.push_back(Block{block, r});
    RT_POISON(block, r);
    pl.bytes += r;
    // Over a limit: the oldest go.
    std::size_t drop = 0;
    std::size_t left = pl.bytes;
    while (left > kMaxCachedBytes || pl.blocks.size() - drop > static_cast<std::size_t>(kMaxBlocks)) {
      left -= pl.blocks[drop].bytes;
      ++drop;
    }
    for (std::size_t i = 0; i < drop; ++i) {
      RT_UNPOISON(pl.blocks[i].p, pl.blocks[i].bytes);
      std::free(pl.blocks[i].p);
    }
    pl.blocks.erase(pl.blocks.begin(), pl.blocks.begin() + static_cast<std::ptrdiff_t>(drop));
    pl.bytes = left;
  }
}

std::size_t cached_bytes() {
  Pool& pl = pool();
  const std::lock_guard<std::mutex> lock(pl.mu);
  return pl.bytes;
}

void trim() {
  Pool& pl = pool();
  const std::lock_guard<std::mutex> lock(pl.mu);
  for (const Block& b : pl.blocks) {
    RT_UNPOISON(b.p, b.bytes);
    std::free(b.p);
  }
  pl.blocks.clear();
  pl.bytes = 0;
}

}  // namespace rt::frame_pool
