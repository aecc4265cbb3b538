#pragma once
// Framebuffers: linear HDR radiance and the 8-bit image made from it.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <new>
#include <type_traits>
#include <utility>
#include <vector>

#include "core/image/frame_pool.h"
#include "core/integrators/integrator_traits.h"
#include "core/scene/scene.h"

namespace rt {

// An allocator whose value-initialisation leaves a float as it is, so that
// resize(n) does not zero a framebuffer the render overwrites anyway (25 MB
// at 1920x1080, zeroed on one thread before the render threads start);
// resize(n, value) and assign still fill. A buffer of a megabyte or more
// comes from, and goes back to, core/image/frame_pool.h: the next render of the
// same size reuses its pages instead of faulting in fresh ones. So a buffer
// resized without a value holds whatever its last user left (not zeros):
// write every element before reading it.
template <class T>
struct DefaultInitAllocator : std::allocator<T> {
  template <class U>
  struct rebind {
    using other = DefaultInitAllocator<U>;
  };
  using std::allocator<T>::allocator;
  [[nodiscard]] T* allocate(std::size_t n) {
    if (n >= frame_pool::kMinBytes / sizeof(T) && n <= SIZE_MAX / sizeof(T)) {
      return static_cast<T*>(frame_pool::acquire(n * sizeof(T)));
    }
    return std::allocator<T>::allocate(n);
  }
  void deallocate(T* p, std::size_t n) noexcept {
    if (n >= frame_pool::kMinBytes / sizeof(T) && n <= SIZE_MAX / sizeof(T)) {
      frame_pool::release(p, n * sizeof(T));
      return;
    }
    std::allocator<T>::deallocate(p, n);
  }
  template <class U>
  void construct(U* p) noexcept(std::is_nothrow_default_constructible_v<U>) {
    ::new (static_cast<void*>(p)) U;
  }
  template <class U, class... Args>
  void construct(U* p, Args&&... args) {
    ::new (static_cast<void*>(p)) U(std::forward<Args>(args)...);
  }
};

using FloatBuffer = std::vector<float, DefaultInitAllocator<float>>;

// Linear RGB radiance, rows top to bottom, 3 floats a pixel.
struct HdrImage {
  int width = 0;
  int height = 0;
  FloatBuffer rgb;
};

// 8-bit RGB, rows top to bottom, 3 bytes a pixel.
struct Image8 {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> rgb;
};

// Each integrator's images use the tone map its traits name
// (core/integrators/integrator_traits.h): ToneMap::aces_gamma (whitted, path)
// or ToneMap::clamp (flat).
// to_8bit gives encode_channel's byte for every channel, through a table
// (core/image/channel_table.h) rather than a powf per channel.
[[nodiscard]] Image8 to_8bit(const HdrImage& hdr, Integrator integrator);

[[nodiscard]] float aces(float x);
[[nodiscard]] std::uint8_t encode_channel(float linear, ToneMap tone_map);
[[nodiscard]] std::uint8_t encode_channel(float linear, Integrator integrator);  // its traits' tone map

}  // namespace rt
