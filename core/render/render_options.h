#pragma once

#include <cstdint>

namespace rt {

// What a ray past the RAY_DEPTH limit returns (SCENE.md §2).
enum class DepthLimitColor : std::uint8_t { background, black };

// Options that travel beside a scene and never change its meaning.
struct RenderOptions {
  int threads = 0;  // render threads; 0 = all hardware threads
  DepthLimitColor depth_limit_color = DepthLimitColor::background;
  int tile_size = 32;  // pixels per tile side; progress and cancellation are per tile
  // Keys every random number of a render (sample positions, path directions)
  // with the pixel and sample index: the same seed gives the same bytes.
  std::uint64_t seed = 0;
};

}  // namespace rt
