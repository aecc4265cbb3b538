#pragma once
// A small copy of an 8-bit image, for galleries: the longest side at most
// max_side pixels, each output pixel the mean of the source pixels it covers.

#include "core/image/image.h"

namespace rt {

// An image already within max_side is returned as it is. The aspect ratio is
// kept (each side rounded, at least 1 pixel). max_side >= 1.
[[nodiscard]] Image8 thumbnail(const Image8& image, int max_side);

}  // namespace rt
