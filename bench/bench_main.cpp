// rt-bench: for each bench scene and implementation, the median wall time of
// one frame's work over several runs after a warm-up, as one machine-readable
// RESULT line each, then a table. Implementations:
//   ours           the full renderer (rt::render), 1 thread and all threads
//                  (the only row of the path-traced practice3_* scenes)
//   ours-trace     World::intersect/occluded over the frame's recorded rays
//   embree-trace   the same rays through rtcIntersect1/rtcOccluded1
//   embree-trace8  the same rays in packets through rtcIntersect8/rtcOccluded8
//   to-8bit, png-encode (practice2): the frame's tone mapping to 8 bits and
//                  its PNG encode, one thread
//   ours-samples16, ours-progressive16 (practice2): 16 samples a pixel in one
//                  pass and in progressive passes, all threads
// The embree tracers' answers are checked against ours (same object, |dt| <=
// 1e-3 t, same shadow verdict) and the agreement share is printed.

#include <algorithm>
#include <chrono>
#include <ctime>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include "api/scene_text.h"
#include "bench/ray_recorder.h"
#include "bench/trace_ours.h"
#include "core/image_io.h"
#include "core/renderer.h"
#include "core/world.h"
#ifdef RT_BENCH_EMBREE
#include "bench/trace_embree.h"
#endif

namespace {

using Clock = std::chrono::steady_clock;

// Process CPU time in ms: with --clock cpu, for comparing changes on a busy
// machine (time spent waiting for a core is not counted; all threads add up).
double cpu_ms() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) * 1e3 + static_cast<double>(ts.tv_nsec) * 1e-6;
}
bool g_cpu_clock = false;

struct BenchScene {
  std::string name;
  std::string path;  // relative to the data directory
};

struct Result {
  std::string scene, impl;
  int threads = 1;
  double ms = 0.0;
  std::uint64_t rays = 0;
  [[nodiscard]] double mrays_s() const { return ms > 0.0 ? static_cast<double>(rays) / (ms * 1e3) : 0.0; }
};

// Median wall time in ms of `runs` calls of fn after one untimed warm-up.
double median_ms(int runs, const std::function<void()>& fn) {
  fn();
  std::vector<double> ms;
  for (int i = 0; i < runs; ++i) {
    if (g_cpu_clock) {
      const double c0 = cpu_ms();
      fn();
      ms.push_back(cpu_ms() - c0);
      continue;
    }
    const auto t0 = Clock::now();
    fn();
    ms.push_back(std::chrono::duration<double, std::milli>(Clock::now() - t0).count());
  }
  std::sort(ms.begin(), ms.end());
  return ms.size() % 2 == 1 ? ms[ms.size() / 2] : 0.5 * (ms[ms.size() / 2 - 1] + ms[ms.size() / 2]);
}

// `runs` interleaved pairs (a, then b) after one untimed warm-up of each: the
// median time of each and the median of the pairs' ratios b / a. On a busy
// machine the load drifts between measurements taken one after the other;
// the two runs of a pair share it, so the ratio is steadier than the ratio
// of two medians taken minutes apart.
struct PairedTimes {
  double a_ms = 0.0, b_ms = 0.0, ratio = 0.0;
};

double median_of(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  return v.size() % 2 == 1 ? v[v.size() / 2] : 0.5 * (v[v.size() / 2 - 1] + v[v.size() / 2]);
}

PairedTimes paired_ms(int runs, const std::function<void()>& a, const std::function<void()>& b) {
  a();
  b();
  auto time = [](const std::function<void()>& fn) {
    if (g_cpu_clock) {
      const double c0 = cpu_ms();
      fn();
      return cpu_ms() - c0;
    }
    const auto t0 = Clock::now();
    fn();
    return std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  };
  std::vector<double> ta, tb, ratio;
  for (int i = 0; i < runs; ++i) {
    ta.push_back(time(a));
    tb.push_back(time(b));
    ratio.push_back(tb.back() / ta.back());
  }
  return {median_of(ta), median_of(tb), median_of(ratio)};
}

// Share of rays on which `other` answers as ours does.
[[maybe_unused]] double agreement(const rt::bench::TraceAnswers& ours, const rt::bench::TraceAnswers& other) {
  std::uint64_t same = 0;
  for (std::size_t i = 0; i < ours.object.size(); ++i) {
    if (ours.object[i] != other.object[i]) continue;
    if (ours.object[i] == rt::bench::kMissed || std::fabs(ours.t[i] - other.t[i]) <= 1e-3f * ours.t[i]) ++same;
  }
  for (std::size_t i = 0; i < ours.blocked.size(); ++i) same += ours.blocked[i] == other.blocked[i] ? 1 : 0;
  const std::size_t all = ours.object.size() + ours.blocked.size();
  return all == 0 ? 1.0 : static_cast<double>(same) / static_cast<double>(all);
}

void print_result(const Result& r) {
  std::printf("RESULT scene=%s impl=%s threads=%d ms=%.3f rays=%llu mrays_s=%.2f\n", r.scene.c_str(),
              r.impl.c_str(), r.threads, r.ms, static_cast<unsigned long long>(r.rays), r.mrays_s());
  std::fflush(stdout);
}

// Samples per pixel (issue 12): 16 samples in one pass against 16 x the
// 1-sample render (goal <= 1.05 x 16), and the same 16 samples in the passes
// of pass_schedule() with a pass callback, as a progressive job renders them
// (goal <= 1.05 x the single pass), the two alternating run by run.
void bench_samples(const std::string& name, const rt::Scene& base, int runs, int threads, std::vector<Result>& results,
                   std::vector<std::string>& notes) {
  rt::RenderOptions options;
  options.threads = threads;
  rt::RenderStats stats;
  const double one_ms = median_ms(runs, [&] { (void)rt::render(base, options, {}, nullptr, &stats); });
  rt::Scene scene = base;
  scene.samples = 16;
  int passes = 0;
  const rt::PassFn on_pass = [&passes](const rt::PassInfo& info, const rt::HdrImage&) { passes = info.passes; };
  // Single pass and progressive alternate, so the overhead is the median
  // ratio of runs that shared the machine's load (paired_ms).
  rt::RenderStats progressive_stats;
  const PairedTimes pair = paired_ms(
      runs, [&] { (void)rt::render(scene, options, {}, nullptr, &stats); },
      [&] { (void)rt::render(scene, options, {}, nullptr, &progressive_stats, on_pass); });
  const double single_ms = pair.a_ms, progressive_ms = pair.b_ms;
  results.push_back(Result{name, "ours-samples16", threads, single_ms, stats.rays});
  print_result(results.back());
  results.push_back(Result{name, "ours-progressive16", threads, progressive_ms, progressive_stats.rays});
  print_result(results.back());
  std::printf("SAMPLES scene=%s threads=%d one_ms=%.3f samples16_ms=%.3f cost=%.3f progressive16_ms=%.3f passes=%d "
              "overhead=%.3f\n",
              name.c_str(), threads, one_ms, single_ms, single_ms / (16.0 * one_ms), progressive_ms, passes,
              pair.ratio);
  notes.push_back(name + ": 16 samples cost " + std::to_string(single_ms / (16.0 * one_ms)) +
                  " x 16 single samples; progressive in " + std::to_string(passes) + " passes " +
                  std::to_string(pair.ratio) + " x the single pass (median of paired runs)");
}

void usage() {
  std::fprintf(stderr,
               "usage: rt-bench [--runs N] [--scene NAME]... [--data DIR] [--clock cpu] [--no-trace]\n"
               "  --runs N      timed runs per measurement after one warm-up (default 7, at least 5)\n"
               "  --scene NAME  practice2, anchor, stress-1k, stress-10k, practice3_1, practice3_2,\n"
               "                practice3_3 (path-traced at 64 samples: 3 runs) (default: all)\n"
               "  --data DIR    the tests/data directory (default: the source tree's)\n"
               "  --clock cpu   report process CPU time instead of wall time (for comparing\n"
               "                changes on a busy machine; not for the published figures)\n"
               "  --no-trace    only the renderer rows (and to-8bit, png-encode), no ray-set tracers\n"
               "  --samples-only  only the SAMPLES line (practice2's samples and progressive rows, at\n"
               "                1 and all threads): the A/B of a pass-schedule change\n");
}

}  // namespace

int main(int argc, char** argv) {
  int runs = 7;
  std::string data = RT_BENCH_DATA;
  std::vector<std::string> only;
  bool trace = true;
  bool samples_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--runs" && i + 1 < argc) {
      runs = std::max(5, std::atoi(argv[++i]));
    } else if (a == "--scene" && i + 1 < argc) {
      only.emplace_back(argv[++i]);
    } else if (a == "--clock" && i + 1 < argc) {
      g_cpu_clock = std::string(argv[++i]) == "cpu";
    } else if (a == "--no-trace") {
      trace = false;
    } else if (a == "--samples-only") {
      samples_only = true;
    } else if (a == "--data" && i + 1 < argc) {
      data = argv[++i];
    } else {
      usage();
      return a == "-h" || a == "--help" ? 0 : 1;
    }
  }

  const std::vector<BenchScene> scenes = {{"practice2", "course/practice2.txt"},
                                          {"anchor", "bench/anchor.txt"},
                                          {"stress-1k", "bench/stress-1k.txt"},
                                          {"stress-10k", "bench/stress-10k.txt"},
                                          {"practice3_1", "course/practice3_1.txt"},
                                          {"practice3_2", "course/practice3_2.txt"},
                                          {"practice3_3", "course/practice3_3.txt"}};
  const int all_threads = static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
  std::vector<Result> results;
  std::vector<std::string> notes;

  for (const BenchScene& bs : scenes) {
    if (!only.empty() && std::find(only.begin(), only.end(), bs.name) == only.end()) continue;
    std::ifstream in(data + "/" + bs.path, std::ios::binary);
    if (!in) {
      std::fprintf(stderr, "rt-bench: cannot read %s/%s\n", data.c_str(), bs.path.c_str());
      return 1;
    }
    const std::string text(std::istreambuf_iterator<char>(in), {});
    rt::api::SceneDecode decoded = rt::api::decode_text_scene(text);
    if (!decoded.ok()) {
      std::fprintf(stderr, "rt-bench: %s does not decode\n", bs.path.c_str());
      return 1;
    }
    const rt::Scene& scene = *decoded.scene;
    // A path-traced frame (its own SAMPLES) takes seconds: fewer runs, and
    // no recorded-ray rows (the recorder replays the Whitted integrator).
    const bool path = scene.integrator == rt::Integrator::path;
    const int render_runs = path ? std::min(runs, 3) : runs;
    if (samples_only) {
      if (bs.name != "practice2") continue;
      bench_samples(bs.name, scene, runs, 1, results, notes);
      if (all_threads > 1) bench_samples(bs.name, scene, runs, all_threads, results, notes);
      continue;
    }

    // The full renderer.
    rt::HdrImage last;
    std::uint64_t frame_rays = 0;
    std::vector<int> thread_counts = {1};
    if (all_threads > 1) thread_counts.push_back(all_threads);
    for (const int threads : thread_counts) {
      rt::RenderOptions options;
      options.threads = threads;
      rt::RenderStats stats;
      const double ms = median_ms(render_runs, [&] { last = rt::render(scene, options, {}, nullptr, &stats); });
      results.push_back(Result{bs.name, "ours", threads, ms, stats.rays});
      print_result(results.back());
      frame_rays = stats.rays;
    }
    if (bs.name == "practice2") bench_samples(bs.name, scene, runs, all_threads, results, notes);
    if (bs.name == "practice2") {
      // The output path of a finished frame, on one thread: tone mapping to
      // 8 bits, then the PNG (rays=0: no rays in these rows).
      rt::Image8 img;
      const double to8_ms = median_ms(runs, [&] { img = rt::to_8bit(last, scene.integrator); });
      results.push_back(Result{bs.name, "to-8bit", 1, to8_ms, 0});
      print_result(results.back());
      std::size_t bytes = 0;
      const double ms = median_ms(runs, [&] { bytes = rt::encode_png(img).size(); });
      results.push_back(Result{bs.name, "png-encode", 1, ms, 0});
      print_result(results.back());
      std::printf("PNG scene=%s width=%d height=%d ms=%.3f bytes=%zu\n", bs.name.c_str(), img.width, img.height,
                  ms, bytes);
      notes.push_back("PNG encode of " + bs.name + " " + std::to_string(img.width) + "x" +
                      std::to_string(img.height) + ": " + std::to_string(ms) + " ms");
    }

    if (!trace || path) continue;

    // The recorded ray set of one frame, through each tracer on one thread.
    const rt::World world(scene);
    const rt::bench::RaySet rays = rt::bench::record_rays(world, rt::RenderOptions{});
    if (rays.size() != frame_rays) {
      std::fprintf(stderr, "rt-bench: %s: recorded %llu rays but the renderer traced %llu\n", bs.name.c_str(),
                   static_cast<unsigned long long>(rays.size()),
                   static_cast<unsigned long long>(frame_rays));
    }
    rt::bench::TraceAnswers ours;
    ours.resize_for(rays);
    const double ours_ms = median_ms(runs, [&] { rt::bench::trace_ours(world, rays, ours); });
    results.push_back(Result{bs.name, "ours-trace", 1, ours_ms, rays.size()});
    print_result(results.back());

#ifdef RT_BENCH_EMBREE
    const rt::bench::EmbreeTracer embree(scene);
    rt::bench::TraceAnswers theirs;
    theirs.resize_for(rays);
    struct EmbreeImpl {
      const char* name;
      void (rt::bench::EmbreeTracer::*fn)(const rt::bench::RaySet&, rt::bench::TraceAnswers&) const;
    };
    for (const EmbreeImpl& e : {EmbreeImpl{"embree-trace", &rt::bench::EmbreeTracer::trace1},
                                EmbreeImpl{"embree-trace8", &rt::bench::EmbreeTracer::trace8}}) {
      const double ms = median_ms(runs, [&] { (embree.*e.fn)(rays, theirs); });
      results.push_back(Result{bs.name, e.name, 1, ms, rays.size()});
      print_result(results.back());
      const double share = agreement(ours, theirs);
      std::printf("AGREEMENT scene=%s impl=%s share=%.4f%%\n", bs.name.c_str(), e.name, 100.0 * share);
      char note[160];
      std::snprintf(note, sizeof note, "%s: %s agrees with ours on %.4f%% of %llu rays", bs.name.c_str(), e.name,
                    100.0 * share, static_cast<unsigned long long>(rays.size()));
      notes.emplace_back(note);
    }
#endif
  }

  std::printf("\n%-11s %-14s %7s %10s %11s %9s %13s\n", "scene", "impl", "threads", "ms", "rays", "Mrays/s",
              "Mrays/s/thr");
  for (const Result& r : results) {
    std::printf("%-11s %-14s %7d %10.2f %11llu %9.2f %13.2f\n", r.scene.c_str(), r.impl.c_str(), r.threads, r.ms,
                static_cast<unsigned long long>(r.rays), r.mrays_s(), r.mrays_s() / r.threads);
  }
  std::printf("\n");
  for (const std::string& n : notes) std::printf("%s\n", n.c_str());
#ifndef RT_BENCH_EMBREE
  std::printf("embree-trace, embree-trace8: not built (Embree 3 was not found when configuring)\n");
#endif
  return 0;
}
