#pragma once
// Primary rays of SCENE.md §2 and §7: through the point (px + u, py + v)
// of the image plane, image y going down; u = v = 0.5 is the pixel centre.

#include <immintrin.h>

#include <cmath>

#include <glm/geometric.hpp>

#include "core/integrators/radiance_integrator.h"
#include "core/geometry/ray.h"
#include "core/scene/scene.h"

namespace rt {

class CameraRays {
 public:
  explicit CameraRays(const Scene& s)
      : cam_(s.camera),
        tan_x_(std::tan(s.camera.fov_x * 0.5f)),
        tan_y_(tan_x_ * static_cast<float>(s.height) / static_cast<float>(s.width)),
        inv_w_(1.0f / static_cast<float>(s.width)),
        inv_h_(1.0f / static_cast<float>(s.height)) {}

  // The pixel centre's ray.
  [[nodiscard]] Ray at(int px, int py) const { return at(px, py, 0.5f, 0.5f); }

  // u, v in [0, 1): where in the pixel (u = 0 its left edge, v = 0 its top).
  [[nodiscard]] Ray at(int px, int py, float u, float v) const {
    Ray r;
    write(px, py, u, v, r);
    return r;
  }

  // The ray at(px, py, u, v) returns, written into `out` field by field: a Ray built in a
  // temporary and copied into a batch becomes 8- and 16-byte reloads of
  // 4-byte stores, which stall store forwarding on every camera ray.
  void write(int px, int py, float u, float v, Ray& out) const {
    const float x = (2.0f * (static_cast<float>(px) + u) * inv_w_ - 1.0f) * tan_x_;
    const float y = -(2.0f * (static_cast<float>(py) + v) * inv_h_ - 1.0f) * tan_y_;
    const glm::vec3 d = glm::normalize(x * cam_.right + y * cam_.up + cam_.forward);
    out.origin.x = cam_.position.x;
    out.origin.y = cam_.position.y;
    out.origin.z = cam_.position.z;
    out.direction.x = d.x;
    out.direction.y = d.y;
    out.direction.z = d.z;
  }

  // write(ids[i].x, ids[i].y, uv[i].x, uv[i].y, out[i]) for i < n, four
  // rays at a time in SSE lanes. Each lane does write()'s operations in its
  // order (glm's normalize is v * (1 / sqrt(dot(v, v))), its dot
  // (x x + y y) + z z; rt_core has no FMA), so the bits are the same; the
  // point is the throughput of sqrtps and divps where one ray at a time
  // waits on sqrtss and divss.
  void write_n(const PixelSample* ids, const glm::vec2* uv, int n, Ray* out) const {
    int i = 0;
    for (; i + 4 <= n; i += 4) {
      const PixelSample* s = ids + i;
      const glm::vec2* p = uv + i;
      const __m128 px = _mm_setr_ps(static_cast<float>(s[0].x), static_cast<float>(s[1].x),
                                    static_cast<float>(s[2].x), static_cast<float>(s[3].x));
      const __m128 py = _mm_setr_ps(static_cast<float>(s[0].y), static_cast<float>(s[1].y),
                                    static_cast<float>(s[2].y), static_cast<float>(s[3].y));
      const __m128 u = _mm_setr_ps(p[0].x, p[1].x, p[2].x, p[3].x);
      const __m128 v = _mm_setr_ps(p[0].y, p[1].y, p[2].y, p[3].y);
      const __m128 two = _mm_set1_ps(2.0f), one = _mm_set1_ps(1.0f);
      const __m128 x = _mm_mul_ps(
          _mm_sub_ps(_mm_mul_ps(_mm_mul_ps(two, _mm_add_ps(px, u)), _mm_set1_ps(inv_w_)), one), _mm_set1_ps(tan_x_));
      const __m128 yn = _mm_sub_ps(_mm_mul_ps(_mm_mul_ps(two, _mm_add_ps(py, v)), _mm_set1_ps(inv_h_)), one);
      const __m128 y = _mm_mul_ps(_mm_xor_ps(yn, _mm_set1_ps(-0.0f)), _mm_set1_ps(tan_y_));
      __m128 d[3];
      for (int a = 0; a < 3; ++a) {
        d[a] = _mm_add_ps(_mm_add_ps(_mm_mul_ps(x, _mm_set1_ps(cam_.right[a])), _mm_mul_ps(y, _mm_set1_ps(cam_.up[a]))),
                          _mm_set1_ps(cam_.forward[a]));
      }
      const __m128 dot = _mm_add_ps(_mm_add_ps(_mm_mul_ps(d[0], d[0]), _mm_mul_ps(d[1], d[1])), _mm_mul_ps(d[2], d[2]));
      const __m128 r = _mm_div_ps(one, _mm_sqrt_ps(dot));
      alignas(16) float dir[3][4];
      for (int a = 0; a < 3; ++a) _mm_store_ps(dir[a], _mm_mul_ps(d[a], r));
      for (int l = 0; l < 4; ++l) {
        Ray& o = out[i + l];
        o.origin.x = cam_.position.x;
        o.origin.y = cam_.position.y;
        o.origin.z = cam_.position.z;
        o.direction.x = dir[0][l];
        o.direction.y = dir[1][l];
        o.direction.z = dir[2][l];
      }
    }
    for (; i < n; ++i) write(static_cast<int>(ids[i].x), static_cast<int>(ids[i].y), uv[i].x, uv[i].y, out[i]);
  }

 private:
  Camera cam_;
  float tan_x_;
  float tan_y_;
  float inv_w_;
  float inv_h_;
};

}  // namespace rt
