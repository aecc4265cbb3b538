// rt-render: the command-line renderer, as the course's grading bot calls it
// (`run.sh <scene> <out.ppm>`). Exit codes: 0 success, 2 bad scene, 1 otherwise.

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <mutex>
#include <optional>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>

#include "api/codecs/scene_codec.h"
#include "core/image/image_io.h"
#include "core/integrators/integrator_name.h"
#include "core/render/renderer.h"

namespace {

constexpr int kExitOk = 0, kExitFailure = 1, kExitBadScene = 2;

void usage(std::ostream& os) {
  os << "usage: rt-render SCENE OUT [--format png|ppm|pfm|f32] [--threads N]\n"
        "                 [--depth-limit-color background|black] [--integrator whitted|flat|path] [--strict]\n"
        "                 [--samples N] [--seed S] [--variance FILE.pfm] [--size WxH] [--ray-depth N]\n"
        "                 [--background R,G,B] [--ambient R,G,B]\n"
        "  SCENE  a .txt (course format), .json, .gltf or .glb scene, or - for standard input\n"
        "         (a glTF needs --size; its .bin files are read only from beside it)\n"
        "  OUT    the image to write (format from its extension unless --format), or - for standard output\n"
        "  --variance FILE.pfm  also the per-pixel variance of the mean (linear radiance squared, 3-channel\n"
        "         PFM); needs 2 or more samples a pixel\n";
}

bool ends_with(std::string_view s, std::string_view suffix) {
  return s.size() >= suffix.size() && s.substr(s.size() - suffix.size()) == suffix;
}

struct Args {
  std::string scene_path, out_path;
  std::optional<rt::ImageFormat> format;
  std::string variance_path;   // --variance: where the variance of the mean goes
  rt::RenderOptions options;
  rt::api::DecodeOptions decode;
};

bool parse_int(std::string_view v, int& out) {
  const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), out);
  return !v.empty() && ec == std::errc() && p == v.data() + v.size();
}

// "R,G,B": three finite numbers >= 0.
std::optional<glm::vec3> parse_colour(std::string_view v) {
  glm::vec3 c(0.0f);
  for (int k = 0; k < 3; ++k) {
    const std::size_t comma = k < 2 ? v.find(',') : v.size();
    if (comma == std::string_view::npos) return std::nullopt;
    const std::string part(v.substr(0, comma));
    char* end = nullptr;
    const double d = std::strtod(part.c_str(), &end);
    if (part.empty() || end != part.c_str() + part.size() || !std::isfinite(d) || d < 0.0 || d > 3.4e38) return std::nullopt;
    c[k] = static_cast<float>(d);
    v.remove_prefix(std::min(v.size(), comma + 1));
  }
  return c;
}

// An option of the output or of the render (--format, --threads,
// --depth-limit-color, --variance, --seed) with its value: false after saying
// what is wrong; nullopt when `a` is none of them.
std::optional<bool> parse_output_option(std::string_view a, std::string_view v, Args& out) {
  if (a == "--format") {
    out.format = rt::image_format_from_name(v);
    if (!out.format) std::cerr << "rt-render: unknown format '" << v << "'\n";
    return out.format.has_value();
  }
  if (a == "--threads") {
    int t = -1;
    const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), t);
    if (ec != std::errc() || p != v.data() + v.size() || t < 0 || t > 1024) {
      std::cerr << "rt-render: --threads takes a number from 0 (all) to 1024\n";
      return false;
    }
    out.options.threads = t;
    return true;
  }
  if (a == "--depth-limit-color") {
    if (v == "background") out.options.depth_limit_color = rt::DepthLimitColor::background;
    else if (v == "black") out.options.depth_limit_color = rt::DepthLimitColor::black;
    else {
      std::cerr << "rt-render: --depth-limit-color is background or black\n";
      return false;
    }
    return true;
  }
  if (a == "--variance") {
    if (v.empty()) {
      std::cerr << "rt-render: --variance takes a file name\n";
      return false;
    }
    out.variance_path = v;
    return true;
  }
  if (a == "--seed") {
    const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), out.options.seed);
    if (v.empty() || ec != std::errc() || p != v.data() + v.size()) {
      std::cerr << "rt-render: --seed takes a number from 0 to 18446744073709551615\n";
      return false;
    }
    return true;
  }
  return std::nullopt;
}

// An option that overrides the scene (--samples, --size, --ray-depth,
// --background, --ambient, --integrator) with its value; false after saying
// what is wrong.
bool parse_scene_option(std::string_view a, std::string_view v, Args& out) {
  if (a == "--samples") {
    int n = 0;
    const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), n);
    if (ec != std::errc() || p != v.data() + v.size() || n < 1 || n > out.decode.limits.max_samples) {
      std::cerr << "rt-render: --samples takes a number from 1 to " << out.decode.limits.max_samples << "\n";
      return false;
    }
    out.decode.overrides.samples = n;
    return true;
  }
  if (a == "--size") {
    const std::size_t x = v.find('x');
    int w = 0, h = 0;
    const bool ok = x != std::string_view::npos && parse_int(v.substr(0, x), w) && parse_int(v.substr(x + 1), h) &&
                    w >= 1 && h >= 1 && w <= out.decode.limits.max_width && h <= out.decode.limits.max_height;
    if (!ok) {
      std::cerr << "rt-render: --size takes WIDTHxHEIGHT, each from 1 to " << out.decode.limits.max_width << "\n";
      return false;
    }
    out.decode.overrides.width = w;
    out.decode.overrides.height = h;
    return true;
  }
  if (a == "--ray-depth") {
    int d = 0;
    if (!parse_int(v, d) || d < 1 || d > out.decode.limits.max_ray_depth) {
      std::cerr << "rt-render: --ray-depth takes a number from 1 to " << out.decode.limits.max_ray_depth << "\n";
      return false;
    }
    out.decode.overrides.ray_depth = d;
    return true;
  }
  if (a == "--background" || a == "--ambient") {
    const auto c = parse_colour(v);
    if (!c) {
      std::cerr << "rt-render: " << a << " takes R,G,B (three numbers >= 0)\n";
      return false;
    }
    (a == "--background" ? out.decode.overrides.background : out.decode.overrides.ambient) = *c;
    return true;
  }
  // --integrator
  const std::optional<rt::Integrator> integrator = rt::integrator_from_name(v);
  if (!integrator) {
    std::cerr << "rt-render: --integrator is whitted, flat or path\n";
    return false;
  }
  out.decode.overrides.integrator = *integrator;
  return true;
}


// One option with its value (argv[i + 1]); false after saying what is wrong.
bool parse_option(std::string_view a, std::string_view v, Args& out) {
  if (const std::optional<bool> ok = parse_output_option(a, v, out)) return *ok;
  return parse_scene_option(a, v, out);
}

// nullopt: parsed; otherwise the exit code (after --help or a mistake).
std::optional<int> parse_args(int argc, char** argv, Args& out) {
  for (int i = 1; i < argc; ++i) {
    const std::string_view a = argv[i];
    if (a == "-h" || a == "--help") {
      usage(std::cout);
      return kExitOk;
    }
    if (a == "--format" || a == "--threads" || a == "--depth-limit-color" || a == "--integrator" ||
        a == "--samples" || a == "--seed" || a == "--variance" || a == "--size" || a == "--ray-depth" ||
        a == "--background" || a == "--ambient") {
      if (i + 1 >= argc) {
        std::cerr << "rt-render: " << a << " needs a value\n";
        return kExitFailure;
      }
      if (!parse_option(a, argv[++i], out)) return kExitFailure;
    } else if (a == "--strict") {
      out.decode.strict = true;
    } else if (a.size() > 1 && a[0] == '-') {
      std::cerr << "rt-render: unknown option '" << a << "'\n";
      usage(std::cerr);
      return kExitFailure;
    } else if (out.scene_path.empty()) {
      out.scene_path = a;
    } else if (out.out_path.empty()) {
      out.out_path = a;
    } else {
      usage(std::cerr);
      return kExitFailure;
    }
  }
  if (out.scene_path.empty() || out.out_path.empty()) {
    usage(std::cerr);
    return kExitFailure;
  }
  if (!out.format) {
    for (auto f : {rt::ImageFormat::png, rt::ImageFormat::ppm, rt::ImageFormat::pfm, rt::ImageFormat::f32}) {
      if (ends_with(out.out_path, std::string(".") + std::string(rt::image_format_name(f)))) out.format = f;
    }
    if (!out.format) {
      std::cerr << "rt-render: cannot tell the format of '" << out.out_path << "': use --format\n";
      return kExitFailure;
    }
  }
  return std::nullopt;
}

// The output file, opened before the render so that a path it cannot write
// fails at once, not after the render's seconds. Opened without truncating:
// an existing image stays as it was until the new one is written; a file this
// run created is removed again if the run fails before writing it.
class OutputFile {
 public:
  explicit OutputFile(std::string path) : path_(std::move(path)) {}
  OutputFile(const OutputFile&) = delete;
  OutputFile& operator=(const OutputFile&) = delete;
  ~OutputFile() {
    if (fd_ >= 0) ::close(fd_);
    if (created_ && !written_) ::unlink(path_.c_str());
  }

  bool open() {
    fd_ = ::open(path_.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
    if (fd_ >= 0) created_ = true;
    else if (errno == EEXIST) fd_ = ::open(path_.c_str(), O_WRONLY | O_CLOEXEC);
    if (fd_ < 0) return fail();
    return true;
  }

  bool write(const std::string& bytes) {
    struct stat st {};
    if (::fstat(fd_, &st) == 0 && S_ISREG(st.st_mode) && ::ftruncate(fd_, 0) != 0) return fail();  // not a pipe
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::write(fd_, bytes.data() + done, bytes.size() - done);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) return fail();
      done += static_cast<std::size_t>(n);
    }
    const int fd = std::exchange(fd_, -1);
    if (::close(fd) != 0) return fail();
    written_ = true;
    return true;
  }

 private:
  bool fail() const {
    std::cerr << "rt-render: cannot write '" << path_ << "': " << std::strerror(errno) << "\n";
    return false;
  }

  std::string path_;
  int fd_ = -1;
  bool created_ = false;
  bool written_ = false;
};

std::optional<std::string> read_scene(const std::string& path) {
  if (path == "-") {
    std::ostringstream ss;
    ss << std::cin.rdbuf();
    return ss.str();
  }
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    std::cerr << "rt-render: cannot read '" << path << "': " << std::strerror(errno) << "\n";
    return std::nullopt;
  }
  std::string body;
  char buf[1 << 16];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) body.append(buf, n);
  const int err = std::ferror(f) != 0 ? errno : 0;
  std::fclose(f);
  if (err != 0) {
    std::cerr << "rt-render: cannot read '" << path << "': " << std::strerror(err) << "\n";
    return std::nullopt;
  }
  return body;
}

// The scene, or nullopt after printing its errors. Warnings are printed too.
std::optional<rt::Scene> decode(const Args& a, const std::string& body) {
  const auto encoding = rt::api::encoding_from_path(a.scene_path).value_or(rt::api::sniff_encoding(body));
  rt::api::DecodeOptions options = a.decode;
  if (a.scene_path != "-") {  // a .gltf's .bin files: beside it, nowhere else
    const std::size_t slash = a.scene_path.rfind('/');
    options.resource_dir = slash == std::string::npos ? std::string(".") : a.scene_path.substr(0, std::max<std::size_t>(slash, 1));
  }
  rt::api::SceneDecode decoded = rt::api::decode_scene(body, encoding, options);
  for (const auto& w : decoded.warnings) std::cerr << a.scene_path << ": warning: " << rt::api::describe(w) << "\n";
  if (!decoded.ok()) {
    for (const auto& e : decoded.errors) std::cerr << a.scene_path << ": error: " << rt::api::describe(e) << "\n";
    return std::nullopt;
  }
  return std::move(*decoded.scene);
}

// A progress bar on standard error when it is a terminal.
rt::ProgressFn progress_bar(std::mutex& mu) {
  if (isatty(STDERR_FILENO) == 0) return {};
  return [&mu](int done, int total, std::uint64_t) {
    const std::lock_guard lock(mu);
    const int width = 40, filled = done * width / total;
    std::fprintf(stderr, "\r[%.*s%*s] %3d%%", filled, "########################################", width - filled, "",
                 done * 100 / total);
    if (done == total) std::fputc('\n', stderr);
  };
}

std::string encode(const rt::HdrImage& hdr, rt::Integrator integrator, rt::ImageFormat format) {
  switch (format) {
    case rt::ImageFormat::png: return rt::encode_png(rt::to_8bit(hdr, integrator));
    case rt::ImageFormat::ppm: return rt::encode_ppm(rt::to_8bit(hdr, integrator));
    case rt::ImageFormat::pfm: return rt::encode_pfm(hdr);
    case rt::ImageFormat::f32: return rt::encode_f32(hdr);
  }
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  Args args;
  if (const auto exit_code = parse_args(argc, argv, args)) return *exit_code;

  std::optional<OutputFile> out;
  if (args.out_path != "-") {
    out.emplace(args.out_path);
    if (!out->open()) return kExitFailure;
  }
  const auto body = read_scene(args.scene_path);
  if (!body) return kExitFailure;
  const auto scene = decode(args, *body);
  if (!scene) return kExitBadScene;
  std::optional<OutputFile> variance_out;
  if (!args.variance_path.empty()) {
    if (scene->samples <= 1) {
      std::cerr << "rt-render: --variance needs 2 or more samples a pixel (SAMPLES or --samples); the scene has 1\n";
      return kExitFailure;
    }
    variance_out.emplace(args.variance_path);
    if (!variance_out->open()) return kExitFailure;
  }

  std::mutex progress_mutex;
  rt::RenderStats stats;
  rt::HdrImage variance;
  const rt::HdrImage hdr = rt::render(*scene, args.options,
                                      {.progress = progress_bar(progress_mutex),
                                       .stats = &stats,
                                       .variance = variance_out ? &variance : nullptr});
  const std::string bytes = encode(hdr, scene->integrator, *args.format);
  if (variance_out && !variance_out->write(rt::encode_pfm(variance))) return kExitFailure;

  if (!out) {
    std::cout.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    std::cout.flush();
    return std::cout ? kExitOk : kExitFailure;
  }
  return out->write(bytes) ? kExitOk : kExitFailure;
}
