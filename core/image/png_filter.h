#pragma once
// PNG scanline filtering (PNG spec §9): each row of 8-bit RGB becomes a
// filter byte and the row's residuals, Sub (1) or Up (2), whichever has the
// smaller sum of |residual| taken as signed bytes (the usual heuristic; Up
// on a tie goes to Sub, and the first row is always Sub). The choice fixes
// the PNG's bytes, so this is exactly the rule encode_png always used.

#include <cstddef>
#include <cstdint>

namespace rt {

// `rgb`: height rows of width * 3 bytes; `out`: height * (width * 3 + 1) bytes.
void png_filter_rows(const std::uint8_t* rgb, std::size_t width, std::size_t height, std::uint8_t* out);

}  // namespace rt
