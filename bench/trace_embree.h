#pragma once
// The same recorded rays through Embree 3: triangle and mesh objects as
// Embree's native triangle geometry (RTC_GEOMETRY_TYPE_TRIANGLE, world-space
// vertices: one geometry for all TRIANGLE objects, one a mesh object),
// ellipsoids and boxes as one user geometry (their intersection is our
// per-shape code, called back by Embree's BVH), planes analytic beside the
// Embree scene as in our World. Built with RTC_BUILD_QUALITY_HIGH.

#include <cstddef>
#include <memory>

#include "bench/ray_set.h"
#include "core/scene/scene.h"

namespace rt::bench {

class EmbreeTracer {
 public:
  // build_threads: Embree's device threads (the traces below run on the
  // calling thread either way). clock_ms times rtcCommitScene (wall or
  // process CPU time, as rt-bench's --clock asks).
  EmbreeTracer(const Scene& scene, int build_threads, double (*clock_ms)());
  ~EmbreeTracer();
  EmbreeTracer(const EmbreeTracer&) = delete;
  EmbreeTracer& operator=(const EmbreeTracer&) = delete;

  // rtcIntersect1 / rtcOccluded1, one ray at a time.
  void trace1(const RaySet& rays, TraceAnswers& out) const;
  // rtcIntersect8 / rtcOccluded8 over packets of 8 consecutive rays of a kind.
  void trace8(const RaySet& rays, TraceAnswers& out) const;
  // rtcIntersect16 / rtcOccluded16 likewise; only where native16() holds.
  void trace16(const RaySet& rays, TraceAnswers& out) const;
  // Whether this Embree build and CPU trace 16-wide natively (AVX-512).
  [[nodiscard]] bool native16() const;

  // The build: ms of rtcCommitScene, the bytes Embree allocated in it (its
  // memory monitor callback: BVH and leaf data; our vertex and index buffers
  // are shared with it, not counted), and the triangles in the scene.
  [[nodiscard]] double commit_ms() const;
  [[nodiscard]] std::size_t build_bytes() const;
  [[nodiscard]] std::size_t triangles() const;

  struct Impl;  // opaque (the packet tracers of trace_embree.cpp read it)

 private:
  std::unique_ptr<Impl> impl_;
};

}  // namespace rt::bench
