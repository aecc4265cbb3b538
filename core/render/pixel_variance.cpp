#include "core/render/pixel_variance.h"

namespace rt {

float variance_of_mean(const SampleMoments& m, int n) {
  const double dn = n;
  if (!(m.m2 > 0.0)) return 0.0f;  // also maps NaN to 0
  return static_cast<float>(m.m2 / ((dn - 1.0) * dn));
}

void variance_of_mean(const SampleMoments* m, std::size_t count, int n, float* out) {
  for (std::size_t i = 0; i < count; ++i) out[i] = variance_of_mean(m[i], n);
}

}  // namespace rt
