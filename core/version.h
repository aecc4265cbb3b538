#pragma once

namespace rt {

// Bumped whenever a change alters output pixels: cached results are keyed by it.
inline constexpr const char* kRendererVersion = "whitted-1";

}  // namespace rt
