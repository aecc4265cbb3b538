#pragma once
// The variance of a pixel's mean (issue 13 item 4), from the sum and the sum
// of squares of its n sample radiances, per channel, in linear radiance
// squared: s^2 / n, where s^2 = (sum_sq - sum^2 / n) / (n - 1) is the
// unbiased variance of one sample. It is what a noise-aware comparison needs
// (api/grading/grading.h): the mean's standard deviation is its square root.
//
// Worked in double from the float sums, and clamped at 0 (a flat pixel's
// float sums can leave a rounding below it), so the result depends only on
// the two floats and n: the same bytes wherever they were summed.

#include <cstddef>

namespace rt {

// n >= 2 (one sample has no variance estimate: the caller does not ask).
[[nodiscard]] float variance_of_mean(float sum, float sum_sq, int n);

// count floats of sum and sum_sq into out (which may alias neither).
void variance_of_mean(const float* sum, const float* sum_sq, std::size_t count, int n, float* out);

}  // namespace rt
