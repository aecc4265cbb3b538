// rt-render: the command-line renderer, as the course's grading bot calls it
// (`run.sh <scene> <out.ppm>`). Exit codes: 0 success, 2 bad scene, 1 otherwise.

#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <iterator>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>

#include "api/scene_codec.h"
#include "core/image_io.h"
#include "core/renderer.h"

namespace {

constexpr int kExitOk = 0, kExitFailure = 1, kExitBadScene = 2;

void usage(std::ostream& os) {
  os << "usage: rt-render SCENE OUT [--format png|ppm|pfm|f32] [--threads N]\n"
        "                 [--depth-limit-color background|black] [--integrator flat|whitted] [--strict]\n"
        "  SCENE  a .txt (course format) or .json scene, or - for standard input\n"
        "  OUT    the image to write (format from its extension unless --format), or - for standard output\n";
}

bool ends_with(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

std::optional<std::string> read_all(const std::string& path) {
  if (path == "-") {
    std::ostringstream ss;
    ss << std::cin.rdbuf();
    return ss.str();
  }
  std::ifstream in(path, std::ios::binary);
  if (!in) return std::nullopt;
  return std::string(std::istreambuf_iterator<char>(in), {});
}

}  // namespace

int main(int argc, char** argv) {
  std::string scene_path, out_path;
  std::optional<rt::ImageFormat> format;
  std::optional<rt::Integrator> integrator;
  rt::RenderOptions options;
  rt::api::DecodeOptions decode;

  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    auto value = [&](std::string_view name) -> std::optional<std::string_view> {
      if (i + 1 >= argc) {
        std::cerr << "rt-render: " << name << " needs a value\n";
        return std::nullopt;
      }
      return std::string_view(argv[++i]);
    };
    if (a == "-h" || a == "--help") {
      usage(std::cout);
      return kExitOk;
    } else if (a == "--format") {
      const auto v = value(a);
      if (!v) return kExitFailure;
      format = rt::image_format_from_name(*v);
      if (!format) {
        std::cerr << "rt-render: unknown format '" << *v << "'\n";
        return kExitFailure;
      }
    } else if (a == "--threads") {
      const auto v = value(a);
      if (!v) return kExitFailure;
      try {
        options.threads = std::stoi(std::string(*v));
      } catch (...) {
        options.threads = -1;
      }
      if (options.threads < 0 || options.threads > 1024) {
        std::cerr << "rt-render: --threads takes a number from 0 (all) to 1024\n";
        return kExitFailure;
      }
    } else if (a == "--depth-limit-color") {
      const auto v = value(a);
      if (!v) return kExitFailure;
      if (*v == "background") options.depth_limit_color = rt::DepthLimitColor::background;
      else if (*v == "black") options.depth_limit_color = rt::DepthLimitColor::black;
      else {
        std::cerr << "rt-render: --depth-limit-color is background or black\n";
        return kExitFailure;
      }
    } else if (a == "--integrator") {
      const auto v = value(a);
      if (!v) return kExitFailure;
      if (*v == "whitted") integrator = rt::Integrator::whitted;
      else if (*v == "flat") integrator = rt::Integrator::flat;
      else {
        std::cerr << "rt-render: --integrator is flat or whitted\n";
        return kExitFailure;
      }
    } else if (a == "--strict") {
      decode.strict = true;
    } else if (a.size() > 1 && a[0] == '-' && a != "-") {
      std::cerr << "rt-render: unknown option '" << a << "'\n";
      usage(std::cerr);
      return kExitFailure;
    } else if (scene_path.empty()) {
      scene_path = a;
    } else if (out_path.empty()) {
      out_path = a;
    } else {
      usage(std::cerr);
      return kExitFailure;
    }
  }
  if (scene_path.empty() || out_path.empty()) {
    usage(std::cerr);
    return kExitFailure;
  }
  if (!format) {
    for (auto f : {rt::ImageFormat::png, rt::ImageFormat::ppm, rt::ImageFormat::pfm, rt::ImageFormat::f32}) {
      if (ends_with(out_path, std::string(".") + std::string(rt::image_format_name(f)))) format = f;
    }
    if (!format) {
      std::cerr << "rt-render: cannot tell the format of '" << out_path << "': use --format\n";
      return kExitFailure;
    }
  }

  const auto body = read_all(scene_path);
  if (!body) {
    std::cerr << "rt-render: cannot read '" << scene_path << "'\n";
    return kExitFailure;
  }
  const auto encoding = ends_with(scene_path, ".json") ? rt::api::SceneEncoding::json
                        : ends_with(scene_path, ".txt") ? rt::api::SceneEncoding::text
                                                        : rt::api::sniff_encoding(*body);
  rt::api::SceneDecode decoded = rt::api::decode_scene(*body, encoding, decode);
  for (const auto& w : decoded.warnings) std::cerr << scene_path << ": warning: " << rt::api::describe(w) << "\n";
  if (!decoded.ok()) {
    for (const auto& e : decoded.errors) std::cerr << scene_path << ": error: " << rt::api::describe(e) << "\n";
    return kExitBadScene;
  }
  rt::Scene& scene = *decoded.scene;
  if (integrator) scene.integrator = *integrator;

  rt::ProgressFn progress;
  std::mutex progress_mutex;
  if (isatty(STDERR_FILENO) != 0) {
    progress = [&](int done, int total, std::uint64_t) {
      const std::lock_guard lock(progress_mutex);
      const int width = 40, filled = done * width / total;
      std::fprintf(stderr, "\r[%.*s%*s] %3d%%", filled, "########################################",
                   width - filled, "", done * 100 / total);
      if (done == total) std::fputc('\n', stderr);
    };
  }
  rt::RenderStats stats;
  const rt::HdrImage hdr = rt::render(scene, options, progress, nullptr, &stats);

  std::string bytes;
  switch (*format) {
    case rt::ImageFormat::png: bytes = rt::encode_png(rt::to_8bit(hdr, scene.integrator)); break;
    case rt::ImageFormat::ppm: bytes = rt::encode_ppm(rt::to_8bit(hdr, scene.integrator)); break;
    case rt::ImageFormat::pfm: bytes = rt::encode_pfm(hdr); break;
    case rt::ImageFormat::f32: bytes = rt::encode_f32(hdr); break;
  }
  if (out_path == "-") {
    std::cout.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    std::cout.flush();
    return std::cout ? kExitOk : kExitFailure;
  }
  std::ofstream out(out_path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) {
    std::cerr << "rt-render: cannot write '" << out_path << "'\n";
    return kExitFailure;
  }
  return kExitOk;
}
