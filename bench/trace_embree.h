#pragma once
// The same recorded rays through Embree 3: ellipsoids and boxes as one user
// geometry (their intersection is our per-shape code, called back by
// Embree's BVH), planes analytic beside the Embree scene as in our World.

#include <memory>

#include "bench/ray_set.h"
#include "core/scene.h"

namespace rt::bench {

class EmbreeTracer {
 public:
  explicit EmbreeTracer(const Scene& scene);
  ~EmbreeTracer();
  EmbreeTracer(const EmbreeTracer&) = delete;
  EmbreeTracer& operator=(const EmbreeTracer&) = delete;

  // rtcIntersect1 / rtcOccluded1, one ray at a time.
  void trace1(const RaySet& rays, TraceAnswers& out) const;
  // rtcIntersect8 / rtcOccluded8 over packets of 8 consecutive rays of a kind.
  void trace8(const RaySet& rays, TraceAnswers& out) const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace rt::bench
