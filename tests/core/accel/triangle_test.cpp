// Triangles and meshes in the World (SCENE.md §5): watertightness, packet
// against single-ray answers bit for bit, a mesh against its triangles one
// by one, instancing, zero-area triangles, smooth normals, inside/outside,
// ties, and the BVH's invariants. Seeded, a few thousand rays each.

#include <algorithm>
#include <bit>
#include <cstring>
#include <memory>
#include <optional>
#include <random>
#include <set>
#include <string>
#include <vector>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>

#include <gtest/gtest.h>

#include "core/lights/light_sampler.h"
#include "core/render/renderer.h"
#include "core/accel/triangle_bvh.h"
#include "core/accel/world.h"
#include "tests/core/support/mesh_support.h"

namespace rt {
namespace {

using test::cube;
using test::icosphere;
using test::mesh_object;

std::uint32_t bits(float f) { return std::bit_cast<std::uint32_t>(f); }

Scene mesh_scene(const Mesh& m, std::vector<Object> objects) {
  Scene s;
  s.width = 8;
  s.height = 8;
  s.meshes.push_back(std::make_shared<const Mesh>(m));
  s.objects = std::move(objects);
  return s;
}

// Rays from points strictly inside a closed mesh (placed by `o`) aimed at
// its vertices and at points along its edges, all of which must hit it.
void expect_watertight(const Mesh& m, const Object& o, const glm::vec3& inner, std::uint32_t seed) {
  const Scene scene = mesh_scene(m, {o});
  for (const World::Mode mode : {World::Mode::best, World::Mode::tree})
  for (const auto layout : {TriangleBvh::Layout::copied, TriangleBvh::Layout::indexed}) {
    const World world(scene, mode, layout);
    const glm::mat3 l = glm::mat3_cast(glm::normalize(o.rotation)) * o.linear;
    std::mt19937 gen(seed);
    std::uniform_real_distribution<float> u(0.0f, 1.0f);
    std::vector<Ray> rays;
    for (std::size_t i = 0; i < m.indices.size(); i += 3) {
      for (int e = 0; e < 3; ++e) {
        const glm::vec3 a = m.positions[m.indices[i + static_cast<std::size_t>(e)]];
        const glm::vec3 b = m.positions[m.indices[i + static_cast<std::size_t>((e + 1) % 3)]];
        for (const float f : {0.0f, 0.5f, u(gen), u(gen)}) {
          const glm::vec3 target = o.position + l * (a + f * (b - a));
          for (const glm::vec3 from : {inner, o.position + l * (0.3f * glm::vec3(u(gen), u(gen), u(gen)) - 0.15f)}) {
            rays.push_back(Ray{from, glm::normalize(target - from)});
          }
        }
      }
    }
    std::vector<std::optional<Hit>> hits(rays.size());
    world.intersect_n(rays.data(), static_cast<int>(rays.size()), hits.data());
    std::vector<float> far(rays.size(), 1e30f);
    std::vector<char> blocked(rays.size());
    world.occluded_n(rays.data(), far.data(), static_cast<int>(rays.size()), reinterpret_cast<bool*>(blocked.data()));
    int missed = 0;
    for (std::size_t i = 0; i < rays.size(); ++i) {
      const std::optional<Hit> single = world.intersect(rays[i]);
      if (!single || !hits[i] || !blocked[i] || !world.occluded(rays[i], 1e30f)) ++missed;
      if (single) {
        EXPECT_TRUE(single->inside) << "ray " << i << " from inside";
      }
    }
    EXPECT_EQ(missed, 0) << "of " << rays.size() << " rays, mode " << static_cast<int>(mode);
  }
}

TEST(Triangles, no_ray_from_inside_slips_through_an_edge_or_vertex) {
  expect_watertight(icosphere(2), mesh_object(0), glm::vec3(0.0f), 1);
  expect_watertight(cube(), mesh_object(0), glm::vec3(0.01f, -0.02f, 0.03f), 2);
  expect_watertight(cube(), mesh_object(0), glm::vec3(0.0f), 3);  // rays along the diagonals
  const glm::quat q = glm::angleAxis(0.7f, glm::normalize(glm::vec3(1.0f, 2.0f, 3.0f)));
  const glm::mat3 scale{glm::vec3(2.0f, 0.0f, 0.0f), glm::vec3(0.3f, 0.5f, 0.0f), glm::vec3(0.0f, 0.0f, 1.5f)};
  expect_watertight(icosphere(1), mesh_object(0, {3.0f, -1.0f, 2.0f}, q, scale), {3.0f, -1.0f, 2.0f}, 4);
  expect_watertight(cube(), mesh_object(0, {-5.0f, 1.0f, 0.5f}, q, scale), {-5.0f, 1.0f, 0.5f}, 5);
}

// A soup of random triangles (some sharing vertices), plus an icosphere
// instance and two analytic objects.
Scene random_scene(std::uint32_t seed, int triangles) {
  std::mt19937 gen(seed);
  std::uniform_real_distribution<float> c(-3.0f, 3.0f), small(-0.6f, 0.6f);
  Mesh m;
  for (int i = 0; i < triangles; ++i) {
    const glm::vec3 base{c(gen), c(gen), c(gen)};
    for (int k = 0; k < 3; ++k) m.positions.push_back(base + glm::vec3(small(gen), small(gen), small(gen)));
    const auto b = static_cast<std::uint32_t>(m.positions.size() - 3);
    m.indices.insert(m.indices.end(), {b, b + 1, b + 2});
    if (i % 3 == 0 && i > 0) m.indices.insert(m.indices.end(), {b, b - 1, b + 1});  // shares an edge
  }
  Scene s = mesh_scene(m, {});
  s.meshes.push_back(std::make_shared<const Mesh>(icosphere(2)));
  Object sphere;
  sphere.shape = ShapeType::ellipsoid;
  sphere.size = glm::vec3(0.7f);
  sphere.position = {1.0f, 0.5f, -1.0f};
  Object plane;
  plane.shape = ShapeType::plane;
  plane.size = {0.0f, 1.0f, 0.0f};
  plane.position = {0.0f, -3.5f, 0.0f};
  s.objects.push_back(sphere);
  s.objects.push_back(mesh_object(0));
  s.objects.push_back(plane);
  s.objects.push_back(mesh_object(1, {-1.0f, 0.0f, 1.0f}, glm::angleAxis(0.4f, glm::vec3(0.0f, 1.0f, 0.0f)),
                                  glm::mat3(glm::vec3(1.5f, 0, 0), glm::vec3(0, 0.8f, 0), glm::vec3(0, 0, 1.2f))));
  for (const Object& t : test::triangle_objects(icosphere(1))) {
    Object moved = t;
    moved.position = {2.0f, -1.0f, 2.0f};
    s.objects.push_back(moved);
  }
  return s;
}

void expect_same(const std::optional<Hit>& a, const std::optional<Hit>& b, const std::string& what) {
  ASSERT_EQ(a.has_value(), b.has_value()) << what;
  if (!a) return;
  EXPECT_EQ(bits(a->t), bits(b->t)) << what;
  EXPECT_EQ(a->object, b->object) << what;
  EXPECT_EQ(a->primitive, b->primitive) << what;
  EXPECT_EQ(bits(a->barycentric.x), bits(b->barycentric.x)) << what;
  EXPECT_EQ(bits(a->barycentric.y), bits(b->barycentric.y)) << what;
  EXPECT_EQ(a->inside, b->inside) << what;
  for (int k = 0; k < 3; ++k) EXPECT_EQ(bits(a->normal[k]), bits(b->normal[k])) << what;
}

TEST(Triangles, packets_answer_lane_by_lane_what_single_rays_answer) {
  for (std::uint32_t seed = 1; seed <= 3; ++seed) {
    const Scene scene = random_scene(seed, 300);
    const auto layout = seed == 2 ? TriangleBvh::Layout::indexed : TriangleBvh::Layout::copied;
    const World tree(scene, World::Mode::tree, layout);
    std::mt19937 gen(seed * 77);
    std::uniform_real_distribution<float> c(-5.0f, 5.0f);
    std::vector<Ray> rays;
    for (int i = 0; i < 2000; ++i) {
      const glm::vec3 from{c(gen), c(gen), c(gen)};
      glm::vec3 to{c(gen) * 0.5f, c(gen) * 0.5f, c(gen) * 0.5f};
      if (i % 8 < 4) to = from + glm::vec3(0.01f * c(gen), 1.0f, 0.02f * c(gen));  // coherent, different axes
      rays.push_back(Ray{from, glm::normalize(to - from)});
    }
    std::vector<float> t_max(rays.size());
    for (std::size_t i = 0; i < rays.size(); ++i) t_max[i] = 0.5f + 0.005f * static_cast<float>(i % 1000);
    for (const World::Mode mode : {World::Mode::best, World::Mode::packets4}) {
      const World world(scene, mode, seed == 3 ? TriangleBvh::Layout::indexed : layout);  // indexed == copied too
      std::vector<std::optional<Hit>> hits(rays.size());
      world.intersect_n(rays.data(), static_cast<int>(rays.size()), hits.data());
      std::vector<char> blocked(rays.size());
      world.occluded_n(rays.data(), t_max.data(), static_cast<int>(rays.size()), reinterpret_cast<bool*>(blocked.data()));
      int hit_count = 0;
      for (std::size_t i = 0; i < rays.size(); ++i) {
        const std::optional<Hit> single = tree.intersect(rays[i]);
        hit_count += single.has_value() ? 1 : 0;
        expect_same(hits[i], single, "seed " + std::to_string(seed) + " ray " + std::to_string(i));
        EXPECT_EQ(blocked[i] != 0, tree.occluded(rays[i], t_max[i])) << "ray " << i;
      }
      EXPECT_GT(hit_count, 500);  // the test means something
    }
  }
}

TEST(Triangles, a_mesh_renders_as_its_triangles_one_by_one) {
  const Mesh m = icosphere(2);
  Scene a = mesh_scene(m, {mesh_object(0)});
  Scene b = a;
  b.meshes.clear();
  b.objects = test::triangle_objects(m);
  for (Scene* s : {&a, &b}) {
    s->width = 48;
    s->height = 32;
    s->camera.position = {0.3f, 0.4f, 3.0f};
    s->ambient = glm::vec3(0.1f);
    Light l;
    l.type = LightType::directional;
    l.intensity = glm::vec3(1.0f);
    l.direction = {1.0f, 1.0f, 1.0f};
    s->lights.push_back(l);
    Object floor;
    floor.shape = ShapeType::plane;
    floor.size = {0.0f, 1.0f, 0.0f};
    floor.position = {0.0f, -1.0f, 0.0f};
    s->objects.push_back(floor);
  }
  a.objects[0].color = glm::vec3(0.8f, 0.5f, 0.2f);
  for (std::size_t i = 0; i + 1 < b.objects.size(); ++i) b.objects[i].color = glm::vec3(0.8f, 0.5f, 0.2f);
  RenderOptions options;
  options.threads = 1;
  const HdrImage ia = render(a, options), ib = render(b, options);
  ASSERT_EQ(ia.rgb.size(), ib.rgb.size());
  EXPECT_EQ(std::memcmp(ia.rgb.data(), ib.rgb.data(), ia.rgb.size() * sizeof(float)), 0);
  float sum = 0.0f;
  for (const float v : ia.rgb) sum += v;
  EXPECT_GT(sum, 10.0f);  // something was lit
}

TEST(Triangles, one_mesh_placed_twice_is_built_once_and_hit_where_each_places_it) {
  const Mesh m = cube();
  const glm::quat q = glm::angleAxis(0.5f, glm::vec3(0.0f, 0.0f, 1.0f));
  const Scene one = mesh_scene(m, {mesh_object(0, {-3.0f, 0.0f, 0.0f})});
  const Scene two = mesh_scene(m, {mesh_object(0, {-3.0f, 0.0f, 0.0f}),
                                   mesh_object(0, {3.0f, 0.0f, 0.0f}, q, glm::mat3(0.5f))});
  const World w1(one), w2(two);
  EXPECT_EQ(w2.mesh_instances(), 2u);
  EXPECT_LT(w2.triangle_bytes(), w1.triangle_bytes() + 1024);  // the BVH is shared
  // Down the z axis onto each: the first cube's face at z = 1, the second's at z = 0.5.
  const auto h1 = w2.intersect(Ray{{-3.0f, 0.2f, 5.0f}, {0.0f, 0.0f, -1.0f}});
  const auto h2 = w2.intersect(Ray{{3.0f, 0.1f, 5.0f}, {0.0f, 0.0f, -1.0f}});
  ASSERT_TRUE(h1 && h2);
  EXPECT_EQ(h1->object, 0u);
  EXPECT_EQ(h2->object, 1u);
  EXPECT_NEAR(h1->t, 4.0f, 1e-5f);
  EXPECT_NEAR(h2->t, 4.5f, 1e-5f);
  EXPECT_NEAR(h2->normal.z, 1.0f, 1e-5f);
  // The scaled, rotated cube spans |x'|, |y'| <= 0.5 in its rotated frame: x = 3 + 0.7 misses it.
  EXPECT_FALSE(w2.intersect(Ray{{3.7f, 0.0f, 5.0f}, {0.0f, 0.0f, -1.0f}}).has_value());
  EXPECT_TRUE(w2.intersect(Ray{{3.4f, 0.0f, 5.0f}, {0.0f, 0.0f, -1.0f}}).has_value());
  EXPECT_LT(h1->primitive, 12u);
  EXPECT_GE(h1->barycentric.x, 0.0f);
  EXPECT_GE(h1->barycentric.y, 0.0f);
  EXPECT_LE(h1->barycentric.x + h1->barycentric.y, 1.0f);
}

TEST(Triangles, zero_area_triangles_are_never_hit) {
  Scene s;
  s.width = s.height = 4;
  const glm::vec3 a{-1.0f, -1.0f, 0.0f}, b{1.0f, -1.0f, 0.0f}, c{0.0f, 1.0f, 0.0f};
  for (const std::array<glm::vec3, 3> v : {std::array{a, a, c}, std::array{a, b, 0.5f * (a + b)},
                                           std::array{c, c, c}}) {
    Object o;
    o.shape = ShapeType::triangle;
    o.vertices = v;
    s.objects.push_back(o);
  }
  Mesh m;
  m.positions = {a, b, c, 0.5f * (a + b)};
  m.indices = {0, 0, 2, 0, 1, 3, 2, 2, 2};
  s.meshes.push_back(std::make_shared<const Mesh>(m));
  s.objects.push_back(mesh_object(0));
  const World world(s);
  EXPECT_EQ(world.mesh_instances(), 0u);
  std::mt19937 gen(9);
  std::uniform_real_distribution<float> u(-1.2f, 1.2f);
  for (int i = 0; i < 500; ++i) {
    const glm::vec3 target{u(gen), i % 2 == 0 ? -1.0f : u(gen), 0.0f};
    const glm::vec3 from{u(gen), u(gen), 2.0f};
    EXPECT_FALSE(world.intersect(Ray{from, glm::normalize(target - from)}).has_value());
  }
}

TEST(Triangles, smooth_normals_interpolate_and_face_the_ray) {
  Mesh m;
  m.positions = {{0.0f, 0.0f, 0.0f}, {1.0f, 0.0f, 0.0f}, {0.0f, 1.0f, 0.0f}};
  m.indices = {0, 1, 2};
  m.normals = {{0.0f, 0.0f, 1.0f}, {1.0f, 0.0f, 1.0f}, {0.0f, 2.0f, 2.0f}};  // any length
  const Scene s = mesh_scene(m, {mesh_object(0)});
  const World world(s);
  const auto h = world.intersect(Ray{{0.25f, 0.5f, 1.0f}, {0.0f, 0.0f, -1.0f}});
  ASSERT_TRUE(h);
  EXPECT_NEAR(h->barycentric.x, 0.25f, 1e-6f);
  EXPECT_NEAR(h->barycentric.y, 0.5f, 1e-6f);
  EXPECT_NEAR(h->normal.z, 1.0f, 1e-6f);
  const glm::vec3 expect = glm::normalize(0.25f * m.normals[0] + 0.25f * m.normals[1] + 0.5f * m.normals[2]);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(h->shading[k], expect[k], 1e-5f);
  // From below: both normals turn to face the ray, the hit is "inside".
  const auto below = world.intersect(Ray{{0.25f, 0.5f, -1.0f}, {0.0f, 0.0f, 1.0f}});
  ASSERT_TRUE(below);
  EXPECT_TRUE(below->inside);
  EXPECT_NEAR(below->normal.z, -1.0f, 1e-6f);
  for (int k = 0; k < 3; ++k) EXPECT_NEAR(below->shading[k], -expect[k], 1e-5f);
  // Flat meshes and analytic shapes: shading is the normal.
  const Scene flat = mesh_scene(cube(), {mesh_object(0)});
  const auto f = World(flat).intersect(Ray{{0.1f, 0.2f, 3.0f}, {0.0f, 0.0f, -1.0f}});
  ASSERT_TRUE(f);
  EXPECT_EQ(f->shading, f->normal);
}

TEST(Triangles, a_closed_mesh_refracts_as_a_solid) {
  const Scene s = mesh_scene(icosphere(2), {mesh_object(0, {0.0f, 0.0f, -4.0f})});
  const World world(s);
  const auto enter = world.intersect(Ray{{0.1f, 0.0f, 0.0f}, {0.0f, 0.0f, -1.0f}});
  ASSERT_TRUE(enter);
  EXPECT_FALSE(enter->inside);
  const auto leave = world.intersect(Ray{enter->point + glm::vec3(0.0f, 0.0f, -1e-3f), {0.0f, 0.0f, -1.0f}});
  ASSERT_TRUE(leave);
  EXPECT_TRUE(leave->inside);
  EXPECT_GT(leave->normal.z, 0.9f);  // flipped to face the ray
  // Through the whole sphere (its facets lie within 0.95 of the centre).
  const float through = leave->t + 1e-3f + enter->t;
  EXPECT_GT(through, 4.0f + 0.95f);
  EXPECT_LT(through, 5.0f);
}

TEST(Triangles, equal_t_goes_to_the_lower_object_then_primitive) {
  Mesh m;
  m.positions = {{-1.0f, -1.0f, 0.0f}, {1.0f, -1.0f, 0.0f}, {0.0f, 1.0f, 0.0f}};
  m.indices = {0, 1, 2, 0, 1, 2};  // the same triangle twice
  Scene s = mesh_scene(m, {});
  Object plane;
  plane.shape = ShapeType::plane;
  plane.size = {0.0f, 0.0f, 1.0f};
  Object tri;
  tri.shape = ShapeType::triangle;
  tri.vertices = {m.positions[0], m.positions[1], m.positions[2]};
  s.objects = {mesh_object(0), tri, tri, plane};
  for (const World::Mode mode : {World::Mode::best, World::Mode::packets4, World::Mode::tree}) {
    const World w(s, mode);
    std::vector<Ray> rays(8, Ray{{0.1f, 0.0f, 2.0f}, {0.0f, 0.0f, -1.0f}});
    std::vector<std::optional<Hit>> hits(rays.size());
    w.intersect_n(rays.data(), 8, hits.data());
    for (const auto& h : hits) {
      ASSERT_TRUE(h);
      EXPECT_EQ(h->object, 0u);
      EXPECT_EQ(h->primitive, 0u);
    }
    Scene later = s;
    later.objects = {plane, tri, mesh_object(0)};
    const auto h = World(later, mode).intersect(rays[0]);
    ASSERT_TRUE(h);
    EXPECT_EQ(h->object, 0u);  // the plane comes first
    later.objects = {tri, plane, tri};
    EXPECT_EQ(World(later, mode).intersect(rays[0])->object, 0u);
    later.objects = {mesh_object(0), tri};
    later.objects[0].position = {0.0f, 0.0f, -1e-3f};
    EXPECT_EQ(World(later, mode).intersect(rays[0])->object, 1u);  // nearer wins over order
  }
}

// Every kept triangle in exactly one leaf; every child box inside its
// parent's slot box and every leaf triangle inside its slot's box.
TEST(Triangles, bvh_leaves_cover_each_triangle_once_inside_their_boxes) {
  // icosphere(6) has 81,920 triangles: past kParallelMin, four subtrees joined.
  static_assert(20 * 4096 >= TriangleBvh::kParallelMin);
  for (const int level : {4, 6})
  for (const auto layout : {TriangleBvh::Layout::indexed, TriangleBvh::Layout::copied}) {
  const Mesh m = icosphere(level);
  const TriangleBvh bvh(m.positions.data(), m.positions.size(), m.indices.data(), m.triangle_count(), layout);
  ASSERT_NE(bvh.nodes(), nullptr);
  std::vector<int> seen(m.triangle_count(), 0);
  auto inside = [](const glm::vec3& p, const Bvh4Node& n, int c) {
    for (int a = 0; a < 3; ++a) {
      if (!(p[a] >= n.bounds[a * 2][c] && p[a] <= n.bounds[a * 2 + 1][c])) return false;
    }
    return true;
  };
  std::vector<std::uint32_t> stack{0};
  while (!stack.empty()) {
    const Bvh4Node& n = bvh.nodes()[stack.back()];
    stack.pop_back();
    for (int c = 0; c < 4; ++c) {
      const std::uint32_t code = n.child[c];
      if (code == 0) continue;
      if ((code & kLeafBit) != 0) {
        const std::uint32_t first = code & kFirstMask, count = (code & ~kLeafBit) >> kCountShift;
        EXPECT_GE(count, 1u);
        EXPECT_LE(count, static_cast<std::uint32_t>(kMaxLeafSize));
        for (std::uint32_t r = first; r < first + count; ++r) {
          const std::uint32_t prim = bvh.prim(r);
          ++seen[prim];
          for (int k = 0; k < 3; ++k) {
            const std::uint32_t v = m.indices[3 * prim + static_cast<std::size_t>(k)];
            if (bvh.records() != nullptr) {
              EXPECT_EQ(bvh.records()[r].v[k], v);
            }
            if (bvh.blocks() != nullptr) {
              for (int a = 0; a < 3; ++a) EXPECT_EQ(bvh.blocks()[r / 4].v[k * 3 + a][r % 4], m.positions[v][a]);
            }
            EXPECT_TRUE(inside(m.positions[v], n, c));
          }
        }
        continue;
      }
      const Bvh4Node& kid = bvh.nodes()[code];
      for (int k = 0; k < 4; ++k) {
        if (kid.child[k] == 0) continue;
        EXPECT_TRUE(inside({kid.bounds[0][k], kid.bounds[2][k], kid.bounds[4][k]}, n, c));
        EXPECT_TRUE(inside({kid.bounds[1][k], kid.bounds[3][k], kid.bounds[5][k]}, n, c));
      }
      stack.push_back(code);
    }
  }
  for (std::size_t i = 0; i < seen.size(); ++i) ASSERT_EQ(seen[i], 1) << "triangle " << i;
  // The memory bound of issue 11 for this mesh: Mesh + BVH per triangle.
  const double per_triangle =
      static_cast<double>(bvh.bytes() + m.positions.size() * 12 + m.indices.size() * 4) / static_cast<double>(m.triangle_count());
  if (layout == TriangleBvh::Layout::indexed) {
    EXPECT_LE(per_triangle, 64.0);
  }
  }
}

// The build is deterministic: 1, 2, 3, 4 or 8 threads make the same nodes,
// leaf records and blocks to the byte (past kParallelMin, where the boxes
// are filled in two halves and the four subtrees are built in parallel).
TEST(Triangles, bvh_is_the_same_for_any_thread_count) {
  const Mesh m = icosphere(6);
  ASSERT_GE(m.triangle_count(), TriangleBvh::kParallelMin);
  for (const auto layout : {TriangleBvh::Layout::indexed, TriangleBvh::Layout::copied}) {
    const TriangleBvh one(m.positions.data(), m.positions.size(), m.indices.data(), m.triangle_count(), layout, 1);
    ASSERT_NE(one.nodes(), nullptr);
    for (const unsigned threads : {2u, 3u, 4u, 8u}) {
      const TriangleBvh many(m.positions.data(), m.positions.size(), m.indices.data(), m.triangle_count(), layout,
                             threads);
      ASSERT_EQ(many.node_count(), one.node_count()) << threads << " threads";
      EXPECT_EQ(std::memcmp(many.nodes(), one.nodes(), one.node_count() * sizeof(Bvh4Node)), 0) << threads;
      ASSERT_EQ(many.record_count(), one.record_count());
      ASSERT_EQ(many.records() == nullptr, one.records() == nullptr);
      if (one.records() != nullptr) {
        EXPECT_EQ(std::memcmp(many.records(), one.records(), one.record_count() * sizeof(TriangleRecord)), 0);
      }
      ASSERT_EQ(many.block_count(), one.block_count());
      if (one.blocks() != nullptr) {
        EXPECT_EQ(std::memcmp(many.blocks(), one.blocks(), one.block_count() * sizeof(TriangleBlock)), 0);
      }
      EXPECT_EQ(many.depth(), one.depth());
      EXPECT_EQ(many.bounds().lo, one.bounds().lo);
      EXPECT_EQ(many.bounds().hi, one.bounds().hi);
    }
  }
}

// A World built on one thread answers as one built on several (the meshes'
// BVHs are built one a thread, each the same for any count).
TEST(Triangles, world_is_the_same_for_any_build_thread_count) {
  const Mesh big = icosphere(6), small = icosphere(3);
  Scene s = mesh_scene(big, {});
  s.meshes.push_back(std::make_shared<const Mesh>(small));
  for (int k = 0; k < 6; ++k) {
    Object o = mesh_object(k % 2 == 0 ? 0 : 1);
    o.position = glm::vec3(2.5f * static_cast<float>(k) - 6.0f, 0.0f, 0.0f);
    s.objects.push_back(o);
  }
  const World one(s, World::Mode::best, TriangleBvh::Layout::automatic, 1);
  const World many(s, World::Mode::best, TriangleBvh::Layout::automatic, 3);
  EXPECT_EQ(many.triangle_bytes(), one.triangle_bytes());
  EXPECT_EQ(many.mesh_instances(), one.mesh_instances());
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  for (int i = 0; i < 2000; ++i) {
    const Ray ray{{u(rng) * 8.0f, u(rng) * 2.0f, 6.0f}, glm::normalize(glm::vec3(u(rng) * 0.3f, u(rng) * 0.3f, -1.0f))};
    const auto a = one.intersect(ray), b = many.intersect(ray);
    ASSERT_EQ(a.has_value(), b.has_value()) << i;
    if (!a) continue;
    EXPECT_EQ(bits(a->t), bits(b->t)) << i;
    EXPECT_EQ(a->object, b->object);
    EXPECT_EQ(a->primitive, b->primitive);
  }
}

// Past kParallelMin the boxes are computed in two halves and the second
// moved down behind the first: with zero-area and out-of-range triangles
// left out of both halves, every other triangle is still in exactly one
// leaf, and the mesh box is theirs.
TEST(Triangles, a_large_mesh_keeps_each_triangle_with_area_once) {
  Mesh m = icosphere(6);
  const std::size_t n = m.triangle_count();
  ASSERT_GE(n, TriangleBvh::kParallelMin);
  std::vector<bool> dropped(n, false);
  for (std::size_t t = 0; t < n; t += t < n / 2 ? 7 : 101) {
    dropped[t] = true;
    if (t % 2 == 0) {
      m.indices[3 * t + 1] = m.indices[3 * t];  // zero area
    } else {
      m.indices[3 * t + 2] = static_cast<std::uint32_t>(m.positions.size());  // out of range
    }
  }
  const TriangleBvh bvh(m.positions.data(), m.positions.size(), m.indices.data(), n, TriangleBvh::Layout::indexed);
  std::vector<int> seen(n, 0);
  for (std::size_t i = 0; i < bvh.node_count(); ++i) {
    for (const std::uint32_t code : bvh.nodes()[i].child) {
      if ((code & kLeafBit) == 0) continue;
      const std::uint32_t first = code & kFirstMask, count = (code & ~kLeafBit) >> kCountShift;
      for (std::uint32_t r = first; r < first + count; ++r) ++seen[bvh.prim(r)];
    }
  }
  Aabb kept;
  for (std::size_t t = 0; t < n; ++t) {
    ASSERT_EQ(seen[t], dropped[t] ? 0 : 1) << "triangle " << t;
    if (dropped[t]) continue;
    for (int k = 0; k < 3; ++k) kept.grow(m.positions[m.indices[3 * t + static_cast<std::size_t>(k)]]);
  }
  EXPECT_EQ(bvh.record_count(), static_cast<std::size_t>(std::count(seen.begin(), seen.end(), 1)));
  EXPECT_EQ(bvh.bounds().lo, kept.lo);
  EXPECT_EQ(bvh.bounds().hi, kept.hi);
}

// Nearest hits on a mesh past kParallelMin (the joined subtrees) against a
// brute-force Moller-Trumbore in double over every triangle.
TEST(Triangles, a_large_mesh_hits_what_brute_force_hits) {
  const Mesh m = icosphere(6);
  const Scene scene = mesh_scene(m, {mesh_object(0, {0.0f, 0.0f, 0.0f}, glm::quat(1.0f, 0.0f, 0.0f, 0.0f),
                                                 glm::mat3(1.0f, 0.0f, 0.0f, 0.0f, 0.7f, 0.0f, 0.0f, 0.0f, 1.3f))});
  const World world(scene);  // keeps a reference to the scene
  std::mt19937 gen(11);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  int hits = 0;
  for (int i = 0; i < 100; ++i) {
    const glm::vec3 from{3.0f * u(gen), 3.0f * u(gen), 3.0f};
    const glm::vec3 d = glm::normalize(glm::vec3(0.5f * u(gen), 0.5f * u(gen), 0.0f) - from);
    double best = 1e300;
    for (std::size_t t = 0; t < m.triangle_count(); ++t) {
      glm::dvec3 v[3];
      for (int k = 0; k < 3; ++k) {
        const glm::vec3 p = m.positions[m.indices[3 * t + static_cast<std::size_t>(k)]];
        v[k] = glm::dvec3(p.x, 0.7 * p.y, 1.3 * p.z);
      }
      const glm::dvec3 e1 = v[1] - v[0], e2 = v[2] - v[0], dd(d), o(from);
      const glm::dvec3 p = glm::cross(dd, e2);
      const double det = glm::dot(e1, p);
      if (det == 0.0) continue;
      const glm::dvec3 s = o - v[0];
      const double b1 = glm::dot(s, p) / det;
      const glm::dvec3 q = glm::cross(s, e1);
      const double b2 = glm::dot(dd, q) / det, tt = glm::dot(e2, q) / det;
      if (b1 >= 0 && b2 >= 0 && b1 + b2 <= 1 && tt > 0 && tt < best) best = tt;
    }
    const auto h = world.intersect(Ray{from, d});
    ASSERT_EQ(h.has_value(), best < 1e300) << "ray " << i;
    if (h) {
      ++hits;
      EXPECT_NEAR(h->t, best, 1e-4 * best) << "ray " << i;
    }
  }
  EXPECT_GT(hits, 30);
}

// An emitting triangle's light density is a density: over uniform sphere
// directions, 4 pi pdf(d) averages to 1. The triangle covers about 1/12 of
// the sphere, so 4 pi pdf is 0 or about 12: variance ~11, and the mean of
// 200k samples has sigma ~0.0075; the tolerance is 4 sigma. Every sampled
// direction has a positive density.
TEST(Triangles, emitting_triangles_are_sampled_with_their_density) {
  Scene s;
  Object t;
  t.shape = ShapeType::triangle;
  t.vertices = {glm::vec3(-1.0f, -0.5f, -1.0f), glm::vec3(1.0f, -0.5f, -1.0f), glm::vec3(0.0f, 1.2f, -1.0f)};
  t.position = {0.1f, 0.0f, 0.0f};
  t.rotation = glm::angleAxis(0.3f, glm::vec3(1.0f, 0.0f, 0.0f));
  t.emission = glm::vec3(1.0f);
  s.objects.push_back(t);
  const LightSampler lights(s);
  ASSERT_EQ(lights.size(), 1u);
  const glm::vec3 x{0.0f, 0.0f, 0.0f};
  std::mt19937 gen(5);
  std::uniform_real_distribution<float> u(0.0f, 1.0f);
  double sum = 0.0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const float z = 1.0f - 2.0f * u(gen), phi = 6.2831853f * u(gen), r = std::sqrt(std::max(0.0f, 1.0f - z * z));
    sum += 4.0 * 3.14159265358979 * lights.pdf(x, glm::vec3(r * std::cos(phi), r * std::sin(phi), z));
  }
  EXPECT_NEAR(sum / n, 1.0, 0.03);
  int zero = 0;
  for (int i = 0; i < 10000; ++i) {
    const float v[4] = {u(gen), u(gen), u(gen), u(gen)};
    if (!(lights.pdf(x, lights.sample(x, v)) > 0.0f)) ++zero;
  }
  EXPECT_LE(zero, 5);  // only a rounding at an edge may miss
}

}  // namespace
}  // namespace rt
