// World, queries: each asks the analytic objects first, then the triangles
// bounded by the objects' hit (a nearer triangle replaces it; equal t goes
// to the lower object and primitive).
#include <algorithm>
#include <array>

#include "core/accel/world.h"

namespace rt {

std::optional<Hit> World::intersect(const Ray& ray, Interval range) const {
  HitRecord best = objects_.trace(ray, range);
  if (!triangles_.empty()) {
    if (!best.hit()) best.t = range.max;
    triangles_.nearest(ray, range.min, range.max, best);
  }
  if (!best.hit()) return std::nullopt;
  std::optional<Hit> hit(std::in_place);
  complete_hit(best, ray, *hit);
  return hit;
}

bool World::occluded(const Ray& ray, float t_max) const {
  if (objects_.occluded(ray, t_max)) return true;
  return !triangles_.empty() && triangles_.occluded(ray, t_max);
}

void World::trace_n(const Ray* rays, int n, HitRecord* out) const {
  objects_.trace_n(rays, n, out);
  if (!triangles_.empty()) triangles_.nearest_n(rays, n, out);
}

void World::occluded_n(const Ray* rays, const float* t_max, int n, bool* blocked) const {
  objects_.occluded_n(rays, t_max, n, blocked);
  if (!triangles_.empty()) triangles_.occluded_n(rays, t_max, n, blocked);
}

void World::complete_hit(const HitRecord& record, const Ray& ray, Hit& h) const {
  if (record.instance >= 0) {
    triangles_.complete_hit(record, ray, h);
  } else {
    objects_.complete_hit(record.record, ray, record.t, h);
  }
}

// trace_n a chunk at a time (a multiple of 8, so the packets are those one
// call would make), then each hit's Hit. Without triangles there is nothing
// to merge into records: the analytic objects' Hits are made directly (one
// pass, the Prim read once; records cost ~9% more instructions on a
// practice2 render).
void World::intersect_n(const Ray* rays, int n, std::optional<Hit>* out) const {
  if (triangles_.empty()) {
    objects_.intersect_n(rays, n, out);
    return;
  }
  constexpr int kChunk = 64;
  HitRecord records[kChunk];
  for (int i = 0; i < n; i += kChunk) {
    const int m = std::min(kChunk, n - i);
    trace_n(rays + i, m, records);
    for (int l = 0; l < m; ++l) {
      const HitRecord& r = records[l];
      if (!r.hit()) {
        out[i + l].reset();
      } else {
        complete_hit(r, rays[i + l], out[i + l].emplace());
      }
    }
  }
}

void World::occluded_n(const RayArrays& rays, const float* t_max, int n, bool* blocked) const {
  if (objects_.packets() && triangles_.empty()) {
    objects_.occluded_n(rays, t_max, n, blocked);
    return;
  }
  constexpr int kChunk = 64;
  std::array<Ray, kChunk> chunk;
  for (int i = 0; i < n; i += kChunk) {
    const int m = std::min(kChunk, n - i);
    rays.from(i).copy_to(m, chunk.data());
    occluded_n(chunk.data(), t_max + i, m, blocked + i);
  }
}

}  // namespace rt
