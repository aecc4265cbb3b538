// core/image/frame_pool.h: a freed framebuffer's block is what the next buffer of
// that size gets; the pool stays within its limits; small buffers never
// enter it; concurrent renders' buffers come and go safely (TSan stage).

#include <gtest/gtest.h>

#include <cstddef>
#include <cstdint>
#include <thread>
#include <vector>

#include "core/image/frame_pool.h"
#include "core/image/image.h"

namespace rt {
namespace {

constexpr std::size_t kFrameFloats = 1920u * 1080u * 3u;  // practice2's framebuffer

TEST(FramePool, a_freed_framebuffer_is_the_next_one_of_its_size) {
  frame_pool::trim();
  const float* first = nullptr;
  {
    FloatBuffer a(kFrameFloats);
    first = a.data();
    a[0] = 1.0f;
    a[kFrameFloats - 1] = 2.0f;
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(first) % (std::uintptr_t{2} << 20), 0u) << "2 MiB-aligned";
  }
  EXPECT_GE(frame_pool::cached_bytes(), kFrameFloats * sizeof(float));
  {
    FloatBuffer b(kFrameFloats);
    EXPECT_EQ(b.data(), first);
    EXPECT_EQ(frame_pool::cached_bytes(), 0u);
  }
  // Cached again; a buffer a quarter of its size does not take it (a block
  // serves at most twice the request), and it stays cached.
  const std::size_t cached = frame_pool::cached_bytes();
  FloatBuffer small(kFrameFloats / 4);
  EXPECT_NE(small.data(), first);
  EXPECT_EQ(frame_pool::cached_bytes(), cached);
}

TEST(FramePool, small_buffers_stay_out_and_the_cache_keeps_its_limits) {
  frame_pool::trim();
  { FloatBuffer tiny(1000); }
  EXPECT_EQ(frame_pool::cached_bytes(), 0u);
  {
    std::vector<FloatBuffer> many;
    for (int i = 0; i < frame_pool::kMaxBlocks + 3; ++i) many.emplace_back(std::size_t{1} << 20);  // 4 MiB each
  }
  const std::size_t kept = static_cast<std::size_t>(frame_pool::kMaxBlocks) * (std::size_t{4} << 20);
  EXPECT_EQ(frame_pool::cached_bytes(), kept);
  {
    // Past kMaxCachedBytes in one block: freed, not kept, and the cached
    // blocks are not evicted to make room for it.
    FloatBuffer huge(frame_pool::kMaxCachedBytes / sizeof(float) + 1);
    huge.back() = 1.0f;
  }
  EXPECT_EQ(frame_pool::cached_bytes(), kept);
  frame_pool::trim();
  EXPECT_EQ(frame_pool::cached_bytes(), 0u);
}

TEST(FramePool, two_threads_taking_and_giving_back) {
  frame_pool::trim();
  auto work = [](int seed) {
    for (int i = 0; i < 200; ++i) {
      FloatBuffer a((std::size_t{1} << 18) * static_cast<std::size_t>(1 + (i + seed) % 3));
      a.front() = static_cast<float>(i);
      a.back() = a.front();
      ASSERT_EQ(a.back(), static_cast<float>(i));
    }
  };
  std::thread t(work, 1);
  work(2);
  t.join();
  EXPECT_LE(frame_pool::cached_bytes(), frame_pool::kMaxCachedBytes);
}

}  // namespace
}  // namespace rt
