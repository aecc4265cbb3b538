// rt-grade: grade a course program the way the course's bot does.
//   rt-grade --program ./run.sh --homework 2 --count 5 --seed S
//            [--time-limit SECONDS] [--server URL] [--work-dir DIR] [--report FILE]
// For each of COUNT random scenes (seeds S, S+1, ...; api/grading/random_scene.h) it
// renders the reference (in this process, or with --server by POST
// /v1/render on a running rt-server), runs PROGRAM SCENE OUT.ppm in its own
// process group with the time limit and its output captured, and judges OUT
// against the reference with the grading service's default policy. Prints a
// table, writes a JSON report, exits 0 when every graded case passes, 1 when
// one fails, 2 on bad usage. A program that crashes, overruns its limit,
// writes nothing or writes garbage fails that case with the reason.

#include <stdlib.h>
#include <unistd.h>

#include <httplib.h>

#include <charconv>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/grading/grading.h"
#include "api/grading/random_scene.h"
#include "api/codecs/scene_text.h"
#include "core/image/image_io.h"
#include "core/integrators/integrator_traits.h"
#include "core/render/renderer.h"
#include "server/cli/program_run.h"

namespace {

namespace fs = std::filesystem;
using nlohmann::json;

int usage() {
  std::cerr << "usage: rt-grade --program PROGRAM --homework 1|2|3|5 --count N --seed S\n"
               "                [--time-limit SECONDS] [--server URL] [--work-dir DIR] [--report FILE]\n";
  return 2;
}

template <class T>
bool parse(std::string_view s, T& out) {
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), out);
  return ec == std::errc() && p == s.data() + s.size();
}

std::optional<std::string> slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  if (!in) return std::nullopt;
  return std::string(std::istreambuf_iterator<char>(in), {});
}

void spit(const fs::path& p, std::string_view bytes) {
  std::ofstream out(p, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

struct Reference {
  std::optional<rt::Image8> image;
  bool path_traced = false;
  std::string error;
};

Reference render_here(const std::string& text) {
  Reference ref;
  const rt::api::SceneDecode d = rt::api::decode_text_scene(text);
  if (!d.ok()) {
    ref.error = "the scene does not decode: " + rt::api::describe(d.errors.front());
    return ref;
  }
  if (rt::traits(d.scene->integrator).noisy) {
    ref.path_traced = true;
    return ref;
  }
  ref.image = rt::to_8bit(rt::render(*d.scene, rt::RenderOptions{}), d.scene->integrator);
  return ref;
}

Reference render_on_server(const std::string& url, const std::string& text) {
  Reference ref;
  httplib::Client cli(url);
  cli.set_read_timeout(std::chrono::seconds(600));
  auto r = cli.Post("/v1/render?format=png&timeout_ms=300000", text, "text/plain");
  if (!r) {
    ref.error = "the server at " + url + " did not answer (" + httplib::to_string(r.error()) + ")";
    return ref;
  }
  if (r->status != 200) {
    ref.error = "the server answered " + std::to_string(r->status) + ": " + r->body.substr(0, 300);
    return ref;
  }
  rt::DecodeResult d = rt::decode_image(r->body, std::int64_t{1} << 28);
  if (!d.image) ref.error = "the server's image does not decode: " + d.error;
  ref.image = std::move(d.image);
  return ref;
}

std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

}  // namespace

int main(int argc, char** argv) {
  std::string program, server, work_dir, report_path;
  int homework = 0, count = 0;
  std::uint64_t seed = 0;
  double time_limit = 10.0;
  bool have_seed = false;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (i + 1 >= argc) return usage();
    const std::string_view v = argv[++i];
    if (a == "--program") program = v;
    else if (a == "--homework" && parse(v, homework)) {}
    else if (a == "--count" && parse(v, count) && count >= 1 && count <= 1000) {}
    else if (a == "--seed" && parse(v, seed)) have_seed = true;
    else if (a == "--time-limit") {
      // strtod needs a terminated string that outlives the end pointer.
      const std::string text(v);
      char* end = nullptr;
      time_limit = std::strtod(text.c_str(), &end);
      if (text.empty() || !(time_limit > 0) || *end != '\0') return usage();
    } else if (a == "--server") server = v;
    else if (a == "--work-dir") work_dir = v;
    else if (a == "--report") report_path = v;
    else return usage();
  }
  if (program.empty() || count < 1 || !have_seed || !rt::api::random_scene_homework_supported(homework)) return usage();
  if (work_dir.empty()) {
    std::string tmpl = (fs::temp_directory_path() / "rt-grade-XXXXXX").string();
    if (::mkdtemp(tmpl.data()) == nullptr) {
      std::cerr << "rt-grade: cannot make a work directory\n";
      return 2;
    }
    work_dir = tmpl;
  }
  std::error_code ec;
  fs::create_directories(work_dir, ec);
  const fs::path dir = fs::absolute(work_dir);
  if (report_path.empty()) report_path = (dir / "report.json").string();

  const rt::api::GradingPolicy policy;
  json cases = json::array();
  int failed = 0, passed = 0;
  std::optional<int> worst;
  double worst_flip = -1;
  std::printf("%-5s %-20s %-9s %7s %8s %8s %7s  %s\n", "case", "seed", "size", "time", "mad", "over%", "flip",
              "result");
  for (int i = 0; i < count; ++i) {
    const std::uint64_t case_seed = seed + static_cast<std::uint64_t>(i);
    const std::string text = *rt::api::random_scene(homework, case_seed);
    const std::string stem = "case" + std::to_string(i);
    const fs::path scene_path = dir / (stem + ".txt"), out_path = dir / (stem + ".ppm");
    spit(scene_path, text);
    fs::remove(out_path, ec);
    json c = {{"index", i}, {"homework", homework}, {"seed", case_seed}, {"scene", scene_path.string()},
              {"output", out_path.string()}};

    const Reference ref = server.empty() ? render_here(text) : render_on_server(server, text);
    const rt::server::ProgramRun run = rt::server::run_program(
        {program, scene_path.string(), out_path.string()},
        std::chrono::milliseconds(static_cast<std::int64_t>(time_limit * 1000)), (dir / (stem + ".stdout")).string(),
        (dir / (stem + ".stderr")).string());
    c["seconds"] = run.seconds;
    c["stdout"] = run.stdout_head;
    c["stderr"] = run.stderr_head;
    c["exit_code"] = run.exit_code;

    std::string reason;
    std::optional<rt::api::CaseVerdict> verdict;
    std::optional<bool> ok;  // nullopt: not graded
    if (!run.started) reason = "the program did not start: " + run.error;
    else if (run.timed_out) reason = "exceeded the time limit of " + fixed(time_limit, 1) + " s (killed)";
    else if (run.signalled) reason = "crashed (signal " + std::to_string(run.signal) + ", " + strsignal(run.signal) + ")";
    else if (run.exit_code != 0) reason = "exited with status " + std::to_string(run.exit_code);
    if (reason.empty()) {
      const auto bytes = slurp(out_path);
      if (!bytes || bytes->empty()) {
        reason = "wrote no image to " + out_path.filename().string();
      } else {
        rt::DecodeResult img = rt::decode_image(*bytes, std::int64_t{1} << 28);
        if (!img.image) {
          reason = "its image does not decode: " + img.error;
        } else if (ref.path_traced) {
          reason = "path-traced scenes are not graded yet (a noise-aware comparison is to come)";
        } else if (!ref.image) {
          reason = "no reference: " + ref.error;
        } else {
          verdict = rt::api::grade_images(*ref.image, *img.image, policy);
          reason = verdict->reason;
          ok = verdict->passed;
          spit(dir / (stem + ".reference.png"), rt::encode_png(*ref.image));
          if (!verdict->diff_png.empty()) spit(dir / (stem + ".diff.png"), verdict->diff_png);
          if (!verdict->flip_png.empty()) spit(dir / (stem + ".flip.png"), verdict->flip_png);
        }
      }
    }
    if (!ok && !(ref.path_traced && reason.rfind("path-traced", 0) == 0)) ok = false;
    if (verdict) c.update(rt::api::verdict_to_json(*verdict, policy));
    c["passed"] = ok ? json(*ok) : json(nullptr);
    c["reason"] = reason;
    if (ok && *ok) ++passed;
    if (ok && !*ok) ++failed;
    // The worst case: failed before passed, then the larger FLIP (a failure
    // without metrics counts as FLIP 2).
    const double badness = (ok && !*ok ? 10.0 : 0.0) + (verdict && verdict->compare ? verdict->flip_mean : 2.0);
    if (ok && badness > worst_flip) {
      worst_flip = badness;
      worst = i;
    }
    const std::string size = ref.image ? std::to_string(ref.image->width) + "x" + std::to_string(ref.image->height) : "-";
    const bool m = verdict && verdict->compare;
    std::printf("%-5d %-20llu %-9s %6.2fs %8s %8s %7s  %s%s\n", i, static_cast<unsigned long long>(case_seed),
                size.c_str(), run.seconds, m ? fixed(verdict->compare->mean_abs_diff, 3).c_str() : "-",
                m ? fixed(100 * verdict->compare->share_over(), 3).c_str() : "-",
                m ? fixed(verdict->flip_mean, 4).c_str() : "-", !ok ? "not graded: " : *ok ? "pass: " : "FAIL: ",
                reason.c_str());
    cases.push_back(std::move(c));
  }
  const int graded = passed + failed;
  json report = {{"program", program},
                 {"homework", homework},
                 {"seed", seed},
                 {"count", count},
                 {"time_limit_s", time_limit},
                 {"generator_version", rt::api::kRandomSceneVersion},
                 {"references", server.empty() ? "in process" : server},
                 {"policy", rt::api::policy_to_json(policy)},
                 {"passed", failed == 0},
                 {"score", graded > 0 ? json(double(passed) / graded) : json(nullptr)},
                 {"worst", worst ? json(*worst) : json(nullptr)},
                 {"work_dir", dir.string()},
                 {"cases", std::move(cases)}};
  spit(report_path, report.dump(2) + "\n");
  std::printf("%d of %d graded cases passed%s; report: %s\n", passed, graded,
              worst ? (", worst case " + std::to_string(*worst)).c_str() : "", report_path.c_str());
  return failed == 0 ? 0 : 1;
}
