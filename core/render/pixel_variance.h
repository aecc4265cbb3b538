#pragma once
// The variance of a pixel's mean (issue 13 item 4), per channel, in linear
// radiance squared: s^2 / n, where s^2 = M2 / (n - 1) is the unbiased
// variance of one sample and M2 the sum of the n sample radiances' squared
// deviations from their mean. It is what a noise-aware comparison needs
// (api/grading/grading.h): the mean's standard deviation is its square root.
//
// M2 is accumulated in double by Welford's update (issue 30 item 8), not as
// float sums of x and x^2: those lose a quiet pixel's spread at thousands of
// samples (1000 + noise of 0.01 over 4096 samples: sum^2 / n and sum_sq
// agree in every bit a float has, and their difference is rounding). The
// moments are added in sample order wherever they are (render(), a
// distributed worker's tile, passes in order), so the result depends only on
// the samples and n: the same bytes wherever they were summed. The mean
// image is not formed from them: it keeps its float sums (renderer.h).

#include <cstddef>

namespace rt {

// One channel's samples so far: their mean and the sum of their squared
// deviations from it. No initialiser: the first sample sets both (buffers of
// them are first touched by the render threads).
struct SampleMoments {
  double mean;
  double m2;
};

// Adds x as sample number k (1-based) of its channel; k == 1 starts over.
inline void add_sample(SampleMoments& m, double x, int k) {
  if (k <= 1) {
    m.mean = x;
    m.m2 = 0.0;
    return;
  }
  const double d = x - m.mean;
  m.mean += d / k;
  m.m2 += d * (x - m.mean);
}

// M2 / ((n - 1) n), clamped at 0 (also NaN to 0). n >= 2 (one sample has no
// variance estimate: the caller does not ask).
[[nodiscard]] float variance_of_mean(const SampleMoments& m, int n);

// count channels of moments into out.
void variance_of_mean(const SampleMoments* m, std::size_t count, int n, float* out);

}  // namespace rt
