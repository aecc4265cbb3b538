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

struct Args {
  std::string program, server, work_dir, report_path;
  int homework = 0, count = 0;
  std::uint64_t seed = 0;
  double time_limit = 10.0;
};

// The command line; nullopt on bad usage.
std::optional<Args> parse_args(int argc, char** argv) {
  Args args;
  bool have_seed = false;
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (i + 1 >= argc) return std::nullopt;
    const std::string_view v = argv[++i];
    if (a == "--program") args.program = v;
    else if (a == "--homework" && parse(v, args.homework)) {}
    else if (a == "--count" && parse(v, args.count) && args.count >= 1 && args.count <= 1000) {}
    else if (a == "--seed" && parse(v, args.seed)) have_seed = true;
    else if (a == "--time-limit") {
      // strtod needs a terminated string that outlives the end pointer.
      const std::string text(v);
      char* end = nullptr;
      args.time_limit = std::strtod(text.c_str(), &end);
      if (text.empty() || !(args.time_limit > 0) || *end != '\0') return std::nullopt;
    } else if (a == "--server") args.server = v;
    else if (a == "--work-dir") args.work_dir = v;
    else if (a == "--report") args.report_path = v;
    else return std::nullopt;
  }
  if (args.program.empty() || args.count < 1 || !have_seed || !rt::api::random_scene_homework_supported(args.homework)) {
    return std::nullopt;
  }
  return args;
}

// The work directory, made (a fresh temporary one without --work-dir);
// nullopt when no temporary one can be made.
std::optional<fs::path> make_work_dir(const std::string& work_dir) {
  std::string path = work_dir;
  if (path.empty()) {
    std::string tmpl = (fs::temp_directory_path() / "rt-grade-XXXXXX").string();
    if (::mkdtemp(tmpl.data()) == nullptr) return std::nullopt;
    path = tmpl;
  }
  std::error_code ec;
  fs::create_directories(path, ec);
  return fs::absolute(path);
}

// How one case went: why, the comparison when there was one, and whether
// it passed (nullopt: not graded).
struct CaseOutcome {
  std::string reason;
  std::optional<rt::api::CaseVerdict> verdict;
  std::optional<bool> ok;
};

// Why the program's run failed before its image could be looked at; empty if it did not.
std::string run_failure(const rt::server::ProgramRun& run, double time_limit) {
  if (!run.started) return "the program did not start: " + run.error;
  if (run.timed_out) return "exceeded the time limit of " + fixed(time_limit, 1) + " s (killed)";
  if (run.signalled) return "crashed (signal " + std::to_string(run.signal) + ", " + strsignal(run.signal) + ")";
  if (run.exit_code != 0) return "exited with status " + std::to_string(run.exit_code);
  return "";
}

// Judges the image the program wrote to out_path against the reference;
// writes the reference and the diff images beside it, named after `stem`.
CaseOutcome judge_output(const fs::path& out_path, const Reference& ref, const rt::api::GradingPolicy& policy,
                         const fs::path& dir, const std::string& stem) {
  CaseOutcome out;
  const auto bytes = slurp(out_path);
  if (!bytes || bytes->empty()) {
    out.reason = "wrote no image to " + out_path.filename().string();
    return out;
  }
  rt::DecodeResult img = rt::decode_image(*bytes, std::int64_t{1} << 28);
  if (!img.image) {
    out.reason = "its image does not decode: " + img.error;
  } else if (ref.path_traced) {
    out.reason = "path-traced scenes are not graded yet (a noise-aware comparison is to come)";
  } else if (!ref.image) {
    out.reason = "no reference: " + ref.error;
  } else {
    out.verdict = rt::api::grade_images(*ref.image, *img.image, policy);
    out.reason = out.verdict->reason;
    out.ok = out.verdict->passed;
    spit(dir / (stem + ".reference.png"), rt::encode_png(*ref.image));
    if (!out.verdict->diff_png.empty()) spit(dir / (stem + ".diff.png"), out.verdict->diff_png);
    if (!out.verdict->flip_png.empty()) spit(dir / (stem + ".flip.png"), out.verdict->flip_png);
  }
  return out;
}

// The counts over the cases, and the worst one: failed before passed, then
// the larger FLIP (a failure without metrics counts as FLIP 2).
struct Tally {
  int passed = 0, failed = 0;
  std::optional<int> worst;
  double worst_flip = -1;

  void add(int index, const CaseOutcome& o) {
    if (o.ok && *o.ok) ++passed;
    if (o.ok && !*o.ok) ++failed;
    const double badness = (o.ok && !*o.ok ? 10.0 : 0.0) + (o.verdict && o.verdict->compare ? o.verdict->flip_mean : 2.0);
    if (o.ok && badness > worst_flip) {
      worst_flip = badness;
      worst = index;
    }
  }
};

void print_header() {
  std::printf("%-5s %-20s %-9s %7s %8s %8s %7s  %s\n", "case", "seed", "size", "time", "mad", "over%", "flip",
              "result");
}

void print_case(int index, std::uint64_t case_seed, const Reference& ref, double seconds, const CaseOutcome& o) {
  const std::string size = ref.image ? std::to_string(ref.image->width) + "x" + std::to_string(ref.image->height) : "-";
  const bool m = o.verdict && o.verdict->compare;
  std::printf("%-5d %-20llu %-9s %6.2fs %8s %8s %7s  %s%s\n", index, static_cast<unsigned long long>(case_seed),
              size.c_str(), seconds, m ? fixed(o.verdict->compare->mean_abs_diff, 3).c_str() : "-",
              m ? fixed(100 * o.verdict->compare->share_over(), 3).c_str() : "-",
              m ? fixed(o.verdict->flip_mean, 4).c_str() : "-", !o.ok ? "not graded: " : *o.ok ? "pass: " : "FAIL: ",
              o.reason.c_str());
}

// Case `index`: writes its scene, renders its reference, runs the program
// on it, judges the output, prints its row, counts it; its JSON report.
json grade_case(const Args& args, const fs::path& dir, int index, const rt::api::GradingPolicy& policy, Tally& tally) {
  const std::uint64_t case_seed = args.seed + static_cast<std::uint64_t>(index);
  const std::string text = *rt::api::random_scene(args.homework, case_seed);
  const std::string stem = "case" + std::to_string(index);
  const fs::path scene_path = dir / (stem + ".txt"), out_path = dir / (stem + ".ppm");
  spit(scene_path, text);
  std::error_code ec;
  fs::remove(out_path, ec);
  json c = {{"index", index}, {"homework", args.homework}, {"seed", case_seed}, {"scene", scene_path.string()},
            {"output", out_path.string()}};

  const Reference ref = args.server.empty() ? render_here(text) : render_on_server(args.server, text);
  const rt::server::ProgramRun run = rt::server::run_program(
      {args.program, scene_path.string(), out_path.string()},
      std::chrono::milliseconds(static_cast<std::int64_t>(args.time_limit * 1000)),
      (dir / (stem + ".stdout")).string(), (dir / (stem + ".stderr")).string());
  c["seconds"] = run.seconds;
  c["stdout"] = run.stdout_head;
  c["stderr"] = run.stderr_head;
  c["exit_code"] = run.exit_code;

  CaseOutcome o;
  o.reason = run_failure(run, args.time_limit);
  if (o.reason.empty()) o = judge_output(out_path, ref, policy, dir, stem);
  if (!o.ok && !(ref.path_traced && o.reason.rfind("path-traced", 0) == 0)) o.ok = false;
  if (o.verdict) c.update(rt::api::verdict_to_json(*o.verdict, policy));
  c["passed"] = o.ok ? json(*o.ok) : json(nullptr);
  c["reason"] = o.reason;
  tally.add(index, o);
  print_case(index, case_seed, ref, run.seconds, o);
  return c;
}

json report_json(const Args& args, const rt::api::GradingPolicy& policy, const Tally& tally, const fs::path& dir,
                 json cases) {
  const int graded = tally.passed + tally.failed;
  return {{"program", args.program},
          {"homework", args.homework},
          {"seed", args.seed},
          {"count", args.count},
          {"time_limit_s", args.time_limit},
          {"generator_version", rt::api::kRandomSceneVersion},
          {"references", args.server.empty() ? "in process" : args.server},
          {"policy", rt::api::policy_to_json(policy)},
          {"passed", tally.failed == 0},
          {"score", graded > 0 ? json(double(tally.passed) / graded) : json(nullptr)},
          {"worst", tally.worst ? json(*tally.worst) : json(nullptr)},
          {"work_dir", dir.string()},
          {"cases", std::move(cases)}};
}

}  // namespace

int main(int argc, char** argv) {
  std::optional<Args> args = parse_args(argc, argv);
  if (!args) return usage();
  const std::optional<fs::path> dir = make_work_dir(args->work_dir);
  if (!dir) {
    std::cerr << "rt-grade: cannot make a work directory\n";
    return 2;
  }
  if (args->report_path.empty()) args->report_path = (*dir / "report.json").string();

  const rt::api::GradingPolicy policy;
  json cases = json::array();
  Tally tally;
  print_header();
  for (int i = 0; i < args->count; ++i) cases.push_back(grade_case(*args, *dir, i, policy, tally));
  spit(args->report_path, report_json(*args, policy, tally, *dir, std::move(cases)).dump(2) + "\n");
  std::printf("%d of %d graded cases passed%s; report: %s\n", tally.passed, tally.passed + tally.failed,
              tally.worst ? (", worst case " + std::to_string(*tally.worst)).c_str() : "", args->report_path.c_str());
  return tally.failed == 0 ? 0 : 1;
}
