// World::trace_n and complete_hit (the lean nearest-hit query and the
// shading Hit built from its answer): on every query path (packets of 16
// where the CPU has AVX-512, 8 and 4, the tree; analytic objects on the packet path and in the tree; mesh
// instances, transformed and smooth-shaded; triangle objects) a record is
// the single-ray intersect's t, object and primitive to the bit, and
// complete_hit rebuilds intersect's whole Hit, also for batches of every
// length (the packet tails).

#include <bit>
#include <cstdint>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

#include <gtest/gtest.h>

#include "core/accel/world.h"
#include "tests/core/support/mesh_support.h"
#include "tests/core/support/ray_columns.h"

namespace rt {
namespace {

std::uint32_t bits(float f) { return std::bit_cast<std::uint32_t>(f); }

// `analytic` ellipsoids and boxes with a ground plane, and triangles: with
// few analytic objects (packet_cost <= 16: the packet path) the 12 triangle
// objects of a cube, else also an icosphere with vertex normals placed
// twice (as given, and rotated, sheared and moved) and a cube mesh (a mesh
// sends the analytic objects into the tree).
Scene scene_with(int analytic) {
  Scene s;
  s.width = 8;
  s.height = 8;
  const bool small = analytic <= 3;
  if (!small) {
    Mesh sphere = test::icosphere(2);
    sphere.normals = sphere.positions;  // unit sphere: the normal is the position
    s.meshes.push_back(std::make_shared<const Mesh>(sphere));
    s.meshes.push_back(std::make_shared<const Mesh>(test::cube()));
    s.objects.push_back(test::mesh_object(0));
    s.objects.push_back(test::mesh_object(0, {2.5f, 0.5f, -1.0f},
                                          glm::angleAxis(0.6f, glm::normalize(glm::vec3(1, 2, 3))),
                                          glm::mat3(glm::vec3(1.4f, 0, 0), glm::vec3(0.3f, 0.7f, 0), glm::vec3(0, 0, 1.1f))));
    s.objects.push_back(test::mesh_object(1, {-2.5f, 0.0f, 1.0f}, glm::angleAxis(0.3f, glm::vec3(0, 1, 0))));
  }
  for (Object t : test::triangle_objects(small ? test::cube() : test::icosphere(0))) {
    t.position = {0.0f, 2.5f, 0.5f};
    for (glm::vec3& v : t.vertices) v *= small ? 2.0f : 1.0f;
    s.objects.push_back(t);
  }
  std::mt19937 gen(7);
  std::uniform_real_distribution<float> c(-4.0f, 4.0f), r(small ? 1.0f : 0.2f, small ? 2.0f : 0.6f);
  for (int i = 0; i < analytic; ++i) {
    Object o;
    o.shape = i % 2 == 0 ? ShapeType::ellipsoid : ShapeType::box;
    o.size = {r(gen), r(gen), r(gen)};
    o.position = {c(gen), c(gen), c(gen)};
    o.rotation = glm::angleAxis(c(gen), glm::normalize(glm::vec3(1.0f, 0.5f, 0.2f)));
    s.objects.push_back(o);
  }
  Object plane;
  plane.shape = ShapeType::plane;
  plane.size = {0.0f, 1.0f, 0.0f};
  plane.position = {0.0f, -4.5f, 0.0f};
  s.objects.push_back(plane);
  return s;
}

// Groups of eight nearly parallel rays (the packet paths) alternating with
// groups of scattered ones (the coherence check's single-ray fallback).
std::vector<Ray> rays_for(std::uint32_t seed, int count) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<float> c(-6.0f, 6.0f), small(-0.05f, 0.05f);
  std::vector<Ray> rays;
  for (int g = 0; static_cast<int>(rays.size()) < count; ++g) {
    const glm::vec3 from{c(gen), c(gen), 7.0f};
    const glm::vec3 dir = glm::normalize(glm::vec3(c(gen), c(gen), -12.0f) - from);
    for (int l = 0; l < 8; ++l) {
      if (g % 2 == 0) {
        rays.push_back(Ray{from + glm::vec3(small(gen), small(gen), 0.0f), glm::normalize(dir + glm::vec3(small(gen), small(gen), small(gen)))});
      } else {
        const glm::vec3 f{c(gen), c(gen), c(gen)};
        rays.push_back(Ray{f, glm::normalize(glm::vec3(c(gen), c(gen), c(gen)) - f)});
      }
    }
  }
  rays.resize(static_cast<std::size_t>(count));
  return rays;
}

void expect_same_hit(const Hit& a, const Hit& b, const std::string& what) {
  EXPECT_EQ(bits(a.t), bits(b.t)) << what;
  EXPECT_EQ(a.object, b.object) << what;
  EXPECT_EQ(a.primitive, b.primitive) << what;
  EXPECT_EQ(a.inside, b.inside) << what;
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(bits(a.point[k]), bits(b.point[k])) << what;
    EXPECT_EQ(bits(a.normal[k]), bits(b.normal[k])) << what;
    EXPECT_EQ(bits(a.shading[k]), bits(b.shading[k])) << what;
  }
  EXPECT_EQ(bits(a.barycentric.x), bits(b.barycentric.x)) << what;
  EXPECT_EQ(bits(a.barycentric.y), bits(b.barycentric.y)) << what;
}

TEST(PacketTraceRecords, records_are_the_single_ray_answers_and_complete_to_its_hits) {
  for (const int analytic : {2, 40}) {  // analytic objects on the packet path, in the tree
    const Scene scene = scene_with(analytic);
    const std::vector<Ray> rays = rays_for(static_cast<std::uint32_t>(analytic), 1200);
    const World reference(scene, World::Mode::tree);
    for (const World::Mode mode : {World::Mode::best, World::Mode::packets8, World::Mode::packets4, World::Mode::tree}) {
      const World world(scene, mode);
      EXPECT_EQ(world.packets(), analytic == 2 && mode != World::Mode::tree);
      const int width = mode == World::Mode::tree       ? 1
                        : mode == World::Mode::packets4 ? 4
                        : !lanes::avx2_available()      ? 4
                        : mode == World::Mode::best && lanes::avx512_available() ? 16
                                                                                 : 8;
      EXPECT_EQ(world.triangle_packet_width(), width);
      // Batches of every length from 1 to 19 (packet tails), then all at once.
      std::vector<HitRecord> records(rays.size());
      std::size_t at = 0;
      for (int len = 1; at < rays.size(); len = len % 19 + 1) {
        const int n = static_cast<int>(std::min<std::size_t>(static_cast<std::size_t>(len), rays.size() - at));
        world.trace_n(rays.data() + at, n, records.data() + at);
        at += static_cast<std::size_t>(n);
      }
      std::vector<HitRecord> whole(rays.size());
      world.trace_n(rays.data(), static_cast<int>(rays.size()), whole.data());
      std::vector<std::optional<Hit>> hits(rays.size());
      world.intersect_n(rays.data(), static_cast<int>(rays.size()), hits.data());
      int triangle_hits = 0, analytic_hits = 0;
      for (std::size_t i = 0; i < rays.size(); ++i) {
        const std::string what = "analytic " + std::to_string(analytic) + " mode " +
                                 std::to_string(static_cast<int>(mode)) + " ray " + std::to_string(i);
        const std::optional<Hit> want = reference.intersect(rays[i]);
        for (const HitRecord& r : {records[i], whole[i]}) {
          ASSERT_EQ(r.hit(), want.has_value()) << what;
          if (!want) continue;
          EXPECT_EQ(bits(r.t), bits(want->t)) << what;
          EXPECT_EQ(r.object, want->object) << what;
          EXPECT_EQ(r.primitive, want->primitive) << what;
          Hit completed;
          world.complete_hit(r, rays[i], completed);
          expect_same_hit(completed, *want, what + " (complete_hit)");
        }
        ASSERT_EQ(hits[i].has_value(), want.has_value()) << what;
        if (!want) continue;
        expect_same_hit(*hits[i], *want, what + " (intersect_n)");
        (scene.objects[want->object].shape == ShapeType::mesh || scene.objects[want->object].shape == ShapeType::triangle
             ? triangle_hits
             : analytic_hits) += 1;
      }
      // The rays meet both kinds (and the mesh's smooth normals), so the
      // comparisons above cover both halves of complete_hit.
      EXPECT_GT(triangle_hits, 100) << "analytic " << analytic;
      EXPECT_GT(analytic_hits, 100) << "analytic " << analytic;
      // Shadow queries given as arrays answer as the same Rays do (a mesh
      // world copies them into Rays; lengths from 2 to 20).
      std::vector<float> t_max(rays.size());
      for (std::size_t i = 0; i < rays.size(); ++i) t_max[i] = 2.0f + 3.0f * static_cast<float>(i % 7);
      const test::RayColumns columns(rays);
      const int n = static_cast<int>(rays.size());
      std::unique_ptr<bool[]> as_rays(new bool[rays.size()]), as_arrays(new bool[rays.size()]);
      world.occluded_n(rays.data(), t_max.data(), n, as_rays.get());
      world.occluded_n(columns.arrays(), t_max.data(), n, as_arrays.get());
      int blocked = 0;
      for (std::size_t i = 0; i < rays.size(); ++i) {
        EXPECT_EQ(as_arrays[i], as_rays[i]) << "analytic " << analytic << " ray " << i;
        blocked += as_rays[i] ? 1 : 0;
      }
      EXPECT_GT(blocked, 100) << "analytic " << analytic;
      EXPECT_LT(blocked, n - 100) << "analytic " << analytic;
    }
  }
}

TEST(PacketTraceRecords, a_miss_is_an_empty_record) {
  const World world(scene_with(2));
  const Ray away{{0.0f, 0.0f, 20.0f}, {0.0f, 0.0f, 1.0f}};
  std::vector<Ray> rays(9, away);
  std::vector<HitRecord> out(rays.size(), HitRecord{1.0f, 0, 0, 0, 0});  // overwritten
  world.trace_n(rays.data(), static_cast<int>(rays.size()), out.data());
  for (const HitRecord& r : out) {
    EXPECT_FALSE(r.hit());
    EXPECT_EQ(r.object, HitRecord::kNone);
    EXPECT_EQ(r.instance, -1);
    EXPECT_EQ(r.t, __builtin_inff());
  }
}

}  // namespace
}  // namespace rt
