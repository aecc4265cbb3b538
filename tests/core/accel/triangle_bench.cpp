// rt-triangle-bench: the triangle BVH's build and trace times on generated
// icospheres against Embree's native triangles (when the build found
// Embree 3): traces on one thread in its CPU time; builds in wall time
// (ours uses up to four threads past 65,536 triangles; Embree gets
// threads=1 unless RT_BENCH_EMBREE_THREADS says otherwise). Not a test: run by hand,
//   build/bin/rt-triangle-bench [levels...]   (default 5 7 8: 20k, 328k, 1.3M triangles)
// Lines: RESULT mesh=icoN triangles=T impl=I ms=M [bytes=B]
// Trace rows trace the same rays: a 512x512 pinhole camera on the sphere
// (coherent) and as many random rays through its box (incoherent).

#include <time.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include <glm/geometric.hpp>

#include "core/accel/triangle_bvh.h"
#include "core/accel/world.h"
#include "tests/core/support/mesh_support.h"

#ifdef RT_BENCH_EMBREE
#include <embree3/rtcore.h>
#endif

namespace {

double cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

double wall_ms() {
  timespec ts{};
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

double process_cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}

// The best of `runs` in the thread's CPU time, or in wall time (`wall`:
// builds, which may use more threads than the calling one).
double g_build_cpu = 0.0;  // the process CPU time of the best wall-time run

template <class Fn>
double best_of(int runs, Fn&& fn, bool wall = false) {
  double best = 1e300;
  for (int i = 0; i < runs; ++i) {
    const double t0 = wall ? wall_ms() : cpu_ms(), c0 = process_cpu_ms();
    fn();
    const double t = (wall ? wall_ms() : cpu_ms()) - t0;
    if (t < best) {
      best = t;
      g_build_cpu = process_cpu_ms() - c0;
    }
  }
  return best;
}

std::vector<rt::Ray> camera_rays(int side) {
  std::vector<rt::Ray> rays;
  const glm::vec3 eye{0.3f, 0.2f, 2.6f};
  for (int y = 0; y < side; ++y) {
    for (int x = 0; x < side; ++x) {
      const glm::vec3 target{(static_cast<float>(x) + 0.5f) / static_cast<float>(side) * 2.4f - 1.2f, (static_cast<float>(y) + 0.5f) / static_cast<float>(side) * 2.4f - 1.2f, 0.0f};
      rays.push_back(rt::Ray{eye, glm::normalize(target - eye)});
    }
  }
  return rays;
}

std::vector<rt::Ray> random_rays(std::size_t n) {
  std::mt19937 gen(7);
  std::uniform_real_distribution<float> u(-1.0f, 1.0f);
  std::vector<rt::Ray> rays;
  while (rays.size() < n) {
    const glm::vec3 a{u(gen), u(gen), u(gen)}, b{u(gen), u(gen), u(gen)};
    if (glm::length(b - a) < 1e-3f) continue;
    rays.push_back(rt::Ray{a * 1.5f, glm::normalize(b - a)});
  }
  return rays;
}

void row(const std::string& mesh, std::size_t tris, const char* impl, double ms, std::size_t bytes = 0) {
  std::printf("RESULT mesh=%s triangles=%zu impl=%s ms=%.2f", mesh.c_str(), tris, impl, ms);
  if (bytes != 0) std::printf(" bytes=%zu bytes_per_triangle=%.1f", bytes, static_cast<double>(bytes) / static_cast<double>(tris));
  std::printf("\n");
  std::fflush(stdout);
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<int> levels;
  for (int i = 1; i < argc; ++i) levels.push_back(std::atoi(argv[i]));
  if (levels.empty()) levels = {5, 7, 8};
  // Every hardware thread, as a render with the default thread count builds.
  const unsigned threads = std::max(1u, std::thread::hardware_concurrency());
  for (const int level : levels) {
    const rt::Mesh mesh = rt::test::icosphere(level);
    const std::string name = "ico" + std::to_string(level);
    const std::size_t tris = mesh.triangle_count();
    const double build_ms = best_of(3, [&] {
      const rt::TriangleBvh bvh(mesh.positions.data(), mesh.positions.size(), mesh.indices.data(), tris,
                                rt::TriangleBvh::Layout::automatic, threads);
    }, true);
    const rt::TriangleBvh bvh(mesh.positions.data(), mesh.positions.size(), mesh.indices.data(), tris,
                              rt::TriangleBvh::Layout::automatic, threads);
    const std::size_t mesh_bytes = mesh.positions.size() * sizeof(glm::vec3) + mesh.indices.size() * 4;
    row(name, tris, "ours-build", build_ms, bvh.bytes());
    std::printf("# ours-build: %.1f ms of CPU in all threads\n", g_build_cpu);
    row(name, tris, "ours-build+mesh", build_ms, bvh.bytes() + mesh_bytes);

    rt::Scene scene;
    scene.width = scene.height = 1;
    scene.meshes.push_back(std::make_shared<const rt::Mesh>(mesh));
    scene.objects.push_back(rt::test::mesh_object(0));
    const rt::World world(scene);
    const std::vector<rt::Ray> sets[2] = {camera_rays(512), random_rays(512 * 512)};
    const char* set_names[2] = {"camera", "random"};
    std::vector<std::optional<rt::Hit>> hits(sets[0].size());
    for (int s = 0; s < 2; ++s) {
      const std::vector<rt::Ray>& rays = sets[s];
      const std::string m = name + "-" + set_names[s];
      std::size_t hit_count = 0;
      const double single = best_of(3, [&] {
        hit_count = 0;
        for (const rt::Ray& r : rays) hit_count += world.intersect(r).has_value() ? 1 : 0;
      });
      row(m, tris, "ours-trace1", single);
      const double packet = best_of(3, [&] {
        for (std::size_t i = 0; i < rays.size(); i += 64) {
          world.intersect_n(rays.data() + i, static_cast<int>(std::min<std::size_t>(64, rays.size() - i)), hits.data() + i);
        }
      });
      row(m, tris, "ours-trace8", packet);
      std::printf("# %s: %zu of %zu rays hit\n", m.c_str(), hit_count, rays.size());
    }

#ifdef RT_BENCH_EMBREE
    const char* et = std::getenv("RT_BENCH_EMBREE_THREADS");
    const std::string config = std::string("threads=") + (et != nullptr ? et : "1");
    RTCDevice device = rtcNewDevice(config.c_str());
    RTCScene es = nullptr;
    const double embree_build = best_of(3, [&] {
      if (es != nullptr) rtcReleaseScene(es);
      es = rtcNewScene(device);
      rtcSetSceneBuildQuality(es, RTC_BUILD_QUALITY_HIGH);
      RTCGeometry g = rtcNewGeometry(device, RTC_GEOMETRY_TYPE_TRIANGLE);
      rtcSetGeometryBuildQuality(g, RTC_BUILD_QUALITY_HIGH);
      auto* v = static_cast<float*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3,
                                                            3 * sizeof(float), mesh.positions.size()));
      for (std::size_t i = 0; i < mesh.positions.size(); ++i) {
        for (int a = 0; a < 3; ++a) v[3 * i + static_cast<std::size_t>(a)] = mesh.positions[i][a];
      }
      auto* idx = static_cast<unsigned*>(rtcSetNewGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3,
                                                                 3 * sizeof(unsigned), tris));
      for (std::size_t i = 0; i < mesh.indices.size(); ++i) idx[i] = mesh.indices[i];
      rtcCommitGeometry(g);
      rtcAttachGeometry(es, g);
      rtcReleaseGeometry(g);
      rtcCommitScene(es);
    }, true);
    row(name, tris, "embree-build", embree_build);
    std::printf("# embree-build: %.1f ms of CPU in all threads\n", g_build_cpu);
    RTCIntersectContext ctx;
    for (int s = 0; s < 2; ++s) {
      const std::vector<rt::Ray>& rays = sets[s];
      const std::string m = name + "-" + set_names[s];
      std::size_t hit_count = 0;
      const double e1 = best_of(3, [&] {
        hit_count = 0;
        for (const rt::Ray& r : rays) {
          rtcInitIntersectContext(&ctx);
          RTCRayHit rh{};
          rh.ray.org_x = r.origin.x;
          rh.ray.org_y = r.origin.y;
          rh.ray.org_z = r.origin.z;
          rh.ray.dir_x = r.direction.x;
          rh.ray.dir_y = r.direction.y;
          rh.ray.dir_z = r.direction.z;
          rh.ray.tnear = 0.0f;
          rh.ray.tfar = __builtin_inff();
          rh.ray.mask = 0xFFFFFFFFu;
          rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
          rtcIntersect1(es, &ctx, &rh);
          hit_count += rh.hit.geomID != RTC_INVALID_GEOMETRY_ID ? 1 : 0;
        }
      });
      row(m, tris, "embree-trace1", e1);
      const double e8 = best_of(3, [&] {
        for (std::size_t i = 0; i < rays.size(); i += 8) {
          rtcInitIntersectContext(&ctx);
          alignas(32) RTCRayHit8 rh;
          alignas(32) int valid[8];
          for (int l = 0; l < 8; ++l) {
            const std::size_t k = std::min(i + static_cast<std::size_t>(l), rays.size() - 1);
            const rt::Ray& r = rays[k];
            valid[l] = i + static_cast<std::size_t>(l) < rays.size() ? -1 : 0;
            rh.ray.org_x[l] = r.origin.x;
            rh.ray.org_y[l] = r.origin.y;
            rh.ray.org_z[l] = r.origin.z;
            rh.ray.dir_x[l] = r.direction.x;
            rh.ray.dir_y[l] = r.direction.y;
            rh.ray.dir_z[l] = r.direction.z;
            rh.ray.tnear[l] = 0.0f;
            rh.ray.tfar[l] = __builtin_inff();
            rh.ray.mask[l] = 0xFFFFFFFFu;
            rh.ray.time[l] = 0.0f;
            rh.ray.flags[l] = 0;
            rh.hit.geomID[l] = RTC_INVALID_GEOMETRY_ID;
          }
          rtcIntersect8(valid, es, &ctx, &rh);
        }
      });
      row(m, tris, "embree-trace8", e8);
      std::printf("# %s: embree %zu of %zu rays hit\n", m.c_str(), hit_count, rays.size());
    }
    rtcReleaseScene(es);
    rtcReleaseDevice(device);
#endif
  }
  return 0;
}
