#pragma once
// Helpers of the path-tracing tests: the PathIntegrator driven directly over
// a pixel's samples (with per-sample statistics), and the block comparison
// the course's references are judged by (issue 13).

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <thread>
#include <vector>

#include <glm/geometric.hpp>

#include "core/image.h"
#include "core/path_integrator.h"
#include "core/rng.h"
#include "core/scene.h"
#include "core/world.h"

namespace rt::test {

// The camera ray of SCENE.md §2 through (px + u, py + v) of the pixel.
inline Ray jittered_camera_ray(const Scene& s, int px, int py, float u, float v) {
  const float tan_x = std::tan(s.camera.fov_x * 0.5f);
  const float tan_y = tan_x * static_cast<float>(s.height) / static_cast<float>(s.width);
  const float x = (2.0f * (static_cast<float>(px) + u) / static_cast<float>(s.width) - 1.0f) * tan_x;
  const float y = -(2.0f * (static_cast<float>(py) + v) / static_cast<float>(s.height) - 1.0f) * tan_y;
  return Ray{s.camera.position, glm::normalize(x * s.camera.right + y * s.camera.up + s.camera.forward)};
}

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
// `each` (the pixel-centre ray for sample 0 of 1, else jittered by the
// sample's own random numbers: dimensions 0 and 1, below the path's).
template <class Each>
void trace_pixel(PathIntegrator& path, const Scene& s, std::uint64_t seed, int px, int py, int samples,
                 Each&& each) {
  std::array<Ray, RadianceIntegrator::kBatch> rays;
  std::array<PixelSample, RadianceIntegrator::kBatch> ids;
  std::array<glm::vec3, RadianceIntegrator::kBatch> out;
  for (int first = 0; first < samples; first += RadianceIntegrator::kBatch) {
    const int n = std::min(RadianceIntegrator::kBatch, samples - first);
    for (int i = 0; i < n; ++i) {
      const auto k = static_cast<std::uint32_t>(first + i);
      CounterRng rng(seed, static_cast<std::uint32_t>(px), static_cast<std::uint32_t>(py), k);
      const float u = samples == 1 ? 0.5f : rng.uniform();
      const float v = samples == 1 ? 0.5f : rng.uniform();
      rays[i] = jittered_camera_ray(s, px, py, u, v);
      ids[i] = PixelSample{static_cast<std::uint32_t>(px), static_cast<std::uint32_t>(py), k};
    }
    path.li_batch(rays.data(), ids.data(), n, out.data());
    for (int i = 0; i < n; ++i) each(out[i]);
  }
}

// A linear image of `samples` per pixel, rows split over `threads` threads
// (each with its own integrator, as the renderer does).
inline HdrImage render_path_direct(const Scene& s, std::uint64_t seed, int samples, bool mis = true,
                                   int threads = 2) {
  const World world(s);
  HdrImage img;
  img.width = s.width;
  img.height = s.height;
  img.rgb.resize(static_cast<std::size_t>(s.width) * static_cast<std::size_t>(s.height) * 3);
  RenderOptions o;
  o.seed = seed;
  std::vector<std::thread> pool;
  for (int t = 0; t < threads; ++t) {
    pool.emplace_back([&, t] {
      PathIntegrator path(world, o);
      path.set_light_sampling(mis);
      for (int y = t; y < s.height; y += threads) {
        for (int x = 0; x < s.width; ++x) {
          glm::vec3 sum(0.0f);
          trace_pixel(path, s, seed, x, y, samples, [&](const glm::vec3& v) { sum += v; });
          float* p = &img.rgb[(static_cast<std::size_t>(y) * static_cast<std::size_t>(s.width) + x) * 3];
          const glm::vec3 mean = sum / static_cast<float>(samples);
          p[0] = mean.r;
          p[1] = mean.g;
          p[2] = mean.b;
        }
      }
    });
  }
  for (auto& th : pool) th.join();
  return img;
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
