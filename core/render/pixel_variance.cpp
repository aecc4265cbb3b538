#include "core/render/pixel_variance.h"

namespace rt {

float variance_of_mean(float sum, float sum_sq, int n) {
  const double s = sum, q = sum_sq, dn = n;
  const double centred = q - s * s / dn;  // sum of squared deviations from the mean
  if (!(centred > 0.0)) return 0.0f;      // also maps NaN to 0
  return static_cast<float>(centred / ((dn - 1.0) * dn));
}

void variance_of_mean(const float* sum, const float* sum_sq, std::size_t count, int n, float* out) {
  for (std::size_t i = 0; i < count; ++i) out[i] = variance_of_mean(sum[i], sum_sq[i], n);
}

}  // namespace rt
