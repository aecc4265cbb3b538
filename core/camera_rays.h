#pragma once
// Primary rays of SCENE.md §2 and §7: through the point (px + u, py + v)
// of the image plane, image y going down; u = v = 0.5 is the pixel centre.

#include <cmath>

#include <glm/geometric.hpp>

#include "core/ray.h"
#include "core/scene.h"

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
    const float x = (2.0f * (static_cast<float>(px) + u) * inv_w_ - 1.0f) * tan_x_;
    const float y = -(2.0f * (static_cast<float>(py) + v) * inv_h_ - 1.0f) * tan_y_;
    return Ray{cam_.position, glm::normalize(x * cam_.right + y * cam_.up + cam_.forward)};
  }

 private:
  Camera cam_;
  float tan_x_;
  float tan_y_;
  float inv_w_;
  float inv_h_;
};

}  // namespace rt
