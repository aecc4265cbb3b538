// rt-compare: compare two images as the grading service does, on their 8-bit
// pixels. PNG and PPM are read as they are; a PFM (linear radiance, as
// rt-render --format pfm writes) is tone-mapped first as the renderer's PNG
// would be (--tonemap). Prints the metrics; with a third argument writes the
// diff image (PNG), with --flip-map PATH the magma LDR-FLIP map (PNG). flip=
// is the LDR-FLIP mean at the default 67 pixels per degree, EXPECTED as the
// reference. Exit codes: 0 compared, 1 otherwise.

#include <cerrno>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <iostream>
#include <optional>
#include <string>
#include <string_view>

#include "core/metrics/flip.h"
#include "core/integrators/integrator_name.h"
#include "core/metrics/image_compare.h"
#include "core/image/image_io.h"
#include "core/image/pfm_decode.h"

namespace {

constexpr int kExitOk = 0, kExitFailure = 1;
constexpr std::int64_t kMaxPixels = std::int64_t{1} << 28;

void usage(std::ostream& os) {
  os << "usage: rt-compare ACTUAL EXPECTED [DIFF.png] [--threshold N] [--tonemap whitted|flat|path] [--flip-map FLIP.png]\n"
        "  ACTUAL, EXPECTED  PNG, PPM or PFM images of the same size\n"
        "  DIFF.png          where they differ (black: equal, blue: within the threshold, red: over it)\n"
        "  --threshold N     a pixel is over when a channel differs by more than N (0..255, default 8)\n"
        "  --tonemap T       how a PFM becomes 8-bit: whitted or path (ACES + gamma, default) or flat (clamp)\n"
        "  --flip-map PATH   writes the LDR-FLIP error map (magma colours) as PNG\n";
}

struct Args {
  std::string files[2];
  std::string diff_path;
  std::string flip_path;
  int threshold = 8;
  rt::Integrator tonemap = rt::Integrator::whitted;
};

// nullopt: parsed; otherwise the exit code (after --help or a mistake).
std::optional<int> parse_args(int argc, char** argv, Args& a) {
  int positional = 0;
  for (int i = 1; i < argc; ++i) {
    const std::string_view s = argv[i];
    if (s == "-h" || s == "--help") {
      usage(std::cout);
      return kExitOk;
    }
    if ((s == "--threshold" || s == "--tonemap" || s == "--flip-map") && i + 1 >= argc) {
      std::cerr << "rt-compare: " << s << " needs a value\n";
      return kExitFailure;
    }
    if (s == "--threshold") {
      const std::string_view v = argv[++i];
      int t = -1;
      const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), t);
      if (ec != std::errc() || p != v.data() + v.size() || t < 0 || t > 255) {
        std::cerr << "rt-compare: --threshold takes a whole number from 0 to 255\n";
        return kExitFailure;
      }
      a.threshold = t;
    } else if (s == "--tonemap") {
      // Tone maps are named as integrators are (core/integrators/integrator_name.h);
      // path renders tone-map as whitted ones do.
      const std::optional<rt::Integrator> t = rt::integrator_from_name(argv[++i]);
      if (!t) {
        std::cerr << "rt-compare: --tonemap is whitted, flat or path\n";
        return kExitFailure;
      }
      a.tonemap = *t;
    } else if (s == "--flip-map") {
      a.flip_path = argv[++i];
    } else if (s.size() > 1 && s[0] == '-') {
      std::cerr << "rt-compare: unknown option '" << s << "'\n";
      usage(std::cerr);
      return kExitFailure;
    } else if (positional < 2) {
      a.files[positional++] = s;
    } else if (a.diff_path.empty()) {
      a.diff_path = s;
    } else {
      usage(std::cerr);
      return kExitFailure;
    }
  }
  if (positional < 2) {
    usage(std::cerr);
    return kExitFailure;
  }
  return std::nullopt;
}

std::optional<std::string> read_file(const std::string& path) {
  std::FILE* f = std::fopen(path.c_str(), "rb");
  if (f == nullptr) {
    std::cerr << "rt-compare: cannot read '" << path << "': " << std::strerror(errno) << "\n";
    return std::nullopt;
  }
  std::string bytes;
  char buf[1 << 16];
  std::size_t n = 0;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) bytes.append(buf, n);
  const bool failed = std::ferror(f) != 0;
  const int err = errno;
  std::fclose(f);
  if (failed) {
    std::cerr << "rt-compare: cannot read '" << path << "': " << std::strerror(err) << "\n";
    return std::nullopt;
  }
  return bytes;
}

std::optional<rt::Image8> load(const std::string& path, rt::Integrator tonemap) {
  const auto bytes = read_file(path);
  if (!bytes) return std::nullopt;
  if (bytes->size() >= 2 && (*bytes)[0] == 'P' && ((*bytes)[1] == 'F' || (*bytes)[1] == 'f')) {
    auto d = rt::decode_pfm(*bytes, kMaxPixels);
    if (!d.image) {
      std::cerr << path << ": " << d.error << "\n";
      return std::nullopt;
    }
    return rt::to_8bit(*d.image, tonemap);
  }
  auto d = rt::decode_image(*bytes, kMaxPixels);
  if (!d.image) {
    std::cerr << path << ": " << d.error << "\n";
    return std::nullopt;
  }
  return std::move(*d.image);
}

bool write_file(const std::string& path, const std::string& bytes) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  bool ok = f != nullptr && std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  int err = errno;
  if (f != nullptr && std::fclose(f) != 0 && ok) {
    ok = false;
    err = errno;
  }
  if (!ok) std::cerr << "rt-compare: cannot write '" << path << "': " << std::strerror(err) << "\n";
  return ok;
}

}  // namespace

int main(int argc, char** argv) {
  Args a;
  if (const auto exit_code = parse_args(argc, argv, a)) return *exit_code;
  std::optional<rt::Image8> img[2];
  for (int k = 0; k < 2; ++k) {
    img[k] = load(a.files[k], a.tonemap);
    if (!img[k]) return kExitFailure;
  }
  if (img[0]->width != img[1]->width || img[0]->height != img[1]->height) {
    std::cerr << "size mismatch: " << img[0]->width << "x" << img[0]->height << " vs " << img[1]->width << "x"
              << img[1]->height << "\n";
    return kExitFailure;
  }
  const auto r = rt::compare_images(*img[0], *img[1], a.threshold);
  const auto f = rt::flip(*img[1], *img[0]);
  std::printf("exact=%.4f%% mad=%.5f max=%d rmse=%.4f psnr=%.2f over%d=%lld (%.4f%%) flip=%.6f\n",
              100 * r.share_exact(), r.mean_abs_diff, r.max_abs_diff, r.rmse, r.psnr_db, a.threshold,
              (long long)r.pixels_over, 100 * r.share_over(), f.mean);
  if (!a.diff_path.empty() &&
      !write_file(a.diff_path, rt::encode_png(rt::diff_image(*img[0], *img[1], a.threshold)))) {
    return kExitFailure;
  }
  if (!a.flip_path.empty() && !write_file(a.flip_path, rt::encode_png(rt::flip_magma(f)))) return kExitFailure;
  return kExitOk;
}
