#pragma once
// Helpers of the path-tracing tests: the PathIntegrator driven directly over
// a pixel's samples (with per-sample statistics), and the block comparison
// the course's references are judged by (issue 13).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <vector>

#include <glm/geometric.hpp>

#include "core/render/camera_rays.h"
#include "core/image/image.h"
#include "core/integrators/path_integrator.h"
#include "core/render/renderer.h"
#include "core/sampling/sampler.h"
#include "core/scene/scene.h"
#include "core/accel/world.h"

namespace rt::test {

// Per channel: the mean of n values and the variance of that mean.
struct MeanEstimate {
  glm::dvec3 mean{0.0};
  glm::dvec3 var_of_mean{0.0};
};

// Accumulates values and gives their mean and the variance of the mean.
class Moments {
 public:
  void add(const glm::vec3& v) {
    const glm::dvec3 d(v);
    sum_ += d;
    sum_sq_ += d * d;
    ++n_;
  }
  [[nodiscard]] MeanEstimate estimate() const {
    const double n = static_cast<double>(n_);
    MeanEstimate e;
    e.mean = sum_ / n;
    e.var_of_mean = glm::max(sum_sq_ / n - e.mean * e.mean, glm::dvec3(0.0)) / (n - 1.0);
    return e;
  }

 private:
  glm::dvec3 sum_{0.0}, sum_sq_{0.0};
  std::int64_t n_ = 0;
};

// Samples [0, samples) of pixel (px, py) through the integrator, each into
// `each`: the camera rays of render_rect (the scene's Sampler and camera),
// but one value per sample instead of their sum.
template <class Each>
void trace_pixel(PathIntegrator& path, const Scene& s, std::uint64_t seed, int px, int py, int samples,
                 Each&& each) {
  const CameraRays camera(s);
  const Sampler sampler(samples, seed);
  std::array<Ray, RadianceIntegrator::kBatch> rays;
  std::array<PixelSample, RadianceIntegrator::kBatch> ids;
  std::array<glm::vec3, RadianceIntegrator::kBatch> out;
  for (int first = 0; first < samples; first += RadianceIntegrator::kBatch) {
    const int n = std::min(RadianceIntegrator::kBatch, samples - first);
    for (int i = 0; i < n; ++i) {
      ids[i] = PixelSample{static_cast<std::uint32_t>(px), static_cast<std::uint32_t>(py),
                           static_cast<std::uint32_t>(first + i)};
      const glm::vec2 p = sampler.pixel_point(ids[i]);
      rays[i] = camera.at(px, py, p.x, p.y);
    }
    path.li_batch(rays.data(), ids.data(), n, out.data());
    for (int i = 0; i < n; ++i) each(out[i]);
  }
}

// The renderer's image of a path-traced scene at `samples` a pixel.
inline HdrImage render_path(Scene s, std::uint64_t seed, int samples, int threads = 2, int tile = 32) {
  s.samples = samples;
  RenderOptions o;
  o.seed = seed;
  o.threads = threads;
  o.tile_size = tile;
  return render(s, o);
}

// Issue 13's measure: the mean absolute difference of the 8x8 block means
// (noise averages out within a block, bias does not) and the mean signed
// difference per channel, both in 0..255 units. Partial blocks at the right
// and bottom edges count with the pixels they have.
struct BlockCompare {
  double block_mad = 0.0;
  std::array<double, 3> bias{};  // actual - expected
};

inline BlockCompare block_compare(const Image8& actual, const Image8& expected, int block = 8) {
  BlockCompare r;
  const int w = actual.width, h = actual.height;
  double mad_sum = 0.0;
  std::int64_t mad_n = 0;
  std::array<double, 3> bias_sum{};
  for (int by = 0; by < h; by += block) {
    for (int bx = 0; bx < w; bx += block) {
      std::array<double, 3> a{}, e{};
      int count = 0;
      for (int y = by; y < std::min(h, by + block); ++y) {
        for (int x = bx; x < std::min(w, bx + block); ++x) {
          const std::size_t i = (static_cast<std::size_t>(y) * static_cast<std::size_t>(w) + x) * 3;
          for (int c = 0; c < 3; ++c) {
            a[c] += actual.rgb[i + c];
            e[c] += expected.rgb[i + c];
          }
          ++count;
        }
      }
      for (int c = 0; c < 3; ++c) {
        mad_sum += std::fabs(a[c] - e[c]) / count;
        bias_sum[c] += a[c] - e[c];
        ++mad_n;
      }
    }
  }
  r.block_mad = mad_sum / static_cast<double>(mad_n);
  for (int c = 0; c < 3; ++c) r.bias[c] = bias_sum[c] / (static_cast<double>(w) * h);
  return r;
}

}  // namespace rt::test
