#include "api/grading/random_scene.h"

#include <array>
#include <charconv>
#include <cmath>
#include <string_view>

#include "core/sampling/rng.h"

namespace rt::api {
namespace {

// A counter-based stream: the i-th draw hashes (seed, homework, i), so the
// sequence is the same on every platform and compiler.
class Draw {
 public:
  Draw(std::uint64_t seed, int homework)
      : key_(mix64(seed ^ 0x5851f42d4c957f2dULL) ^ mix64(std::uint64_t(homework) + 0x14057b7ef767814fULL)) {}
  // Uniform in [0, 1), 53 bits.
  double unit() { return double(mix64(key_ + 0x9e3779b97f4a7c15ULL * ++n_) >> 11) * 0x1p-53; }
  double range(double lo, double hi) { return lo + (hi - lo) * unit(); }
  int integer(int lo, int hi) { return lo + static_cast<int>(unit() * double(hi - lo + 1)); }  // [lo, hi]
  bool chance(double p) { return unit() < p; }

 private:
  std::uint64_t key_;
  std::uint64_t n_ = 0;
};

struct V3 {
  double x, y, z;
};

V3 sub(V3 a, V3 b) { return {a.x - b.x, a.y - b.y, a.z - b.z}; }
V3 cross(V3 a, V3 b) { return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x}; }
V3 normalize(V3 a) {
  const double l = std::sqrt(a.x * a.x + a.y * a.y + a.z * a.z);
  return {a.x / l, a.y / l, a.z / l};
}

// A direction uniform on the sphere (by rejection in the cube: no
// transcendental functions whose last bits could differ by platform
// before the 6 printed digits do).
V3 direction(Draw& d) {
  for (;;) {
    const V3 v{d.range(-1, 1), d.range(-1, 1), d.range(-1, 1)};
    const double l2 = v.x * v.x + v.y * v.y + v.z * v.z;
    if (l2 > 0.01 && l2 <= 1) return normalize(v);
  }
}

// Six significant digits, as the bot prints floats ("%g").
std::string num(double v) {
  std::array<char, 32> buf{};
  const auto r = std::to_chars(buf.data(), buf.data() + buf.size(), v, std::chars_format::general, 6);
  return std::string(buf.data(), r.ptr);
}

class Writer {
 public:
  Writer(Draw& d, bool noisy) : d_(d), noisy_(noisy) {}

  void line(std::string_view cmd, std::initializer_list<double> args = {}) {
    noise_before();
    out_ += cmd;
    for (double a : args) out_.append(" ").append(num(a));
    // The bot's scenes sometimes carry an extra trailing argument.
    if (noisy_ && args.size() > 0 && d_.chance(0.04)) out_.append(" ").append(num(d_.range(0, 1)));
    out_ += "\n";
  }
  void vec(std::string_view cmd, V3 v) { line(cmd, {v.x, v.y, v.z}); }
  void blank() { out_ += "\n"; }
  void raw(std::string_view s) { out_ += s; }
  [[nodiscard]] const std::string& text() const { return out_; }

 private:
  // Comment lines and commands the renderer does not know, now and then.
  void noise_before() {
    if (!noisy_) return;
    static constexpr std::string_view kComments[] = {"# COLOR 1 0 0", "# this object is not used",
                                                     "#NEW_LIGHT", "# TODO: more lights"};
    static constexpr std::string_view kUnknown[] = {"SPECULAR 0.5", "ROUGHNESS 0.25", "SHININESS 32",
                                                    "TEXTURE checker 4", "GAMMA 2.2"};
    if (d_.chance(0.03)) {
      out_ += kComments[static_cast<std::size_t>(d_.integer(0, 3))];
      out_ += "\n";
    }
    if (d_.chance(0.02)) {
      out_ += kUnknown[static_cast<std::size_t>(d_.integer(0, 4))];
      out_ += "\n";
    }
  }

  Draw& d_;
  bool noisy_;
  std::string out_;
};

V3 colour(Draw& d) { return {d.unit(), d.unit(), d.unit()}; }

void camera(Draw& d, Writer& w) {
  const V3 target{d.range(-1, 1), d.range(-0.5, 1.5), d.range(-1, 1)};
  V3 dir = direction(d);
  dir.y = std::fabs(dir.y) * 0.8 + 0.1;  // from above the ground, mostly
  const double dist = d.range(7, 12);
  const V3 pos{target.x + dir.x * dist, target.y + dir.y * dist, target.z + dir.z * dist};
  const V3 forward = normalize(sub(target, pos));
  const V3 right = normalize(cross(forward, {0, 1, 0}));
  const V3 up = cross(right, forward);
  w.vec("CAMERA_POSITION", pos);
  w.vec("CAMERA_RIGHT", right);
  w.vec("CAMERA_UP", up);
  w.vec("CAMERA_FORWARD", forward);
  w.line("CAMERA_FOV_X", {d.range(0.6, 1.6)});
}

// A unit quaternion uniform on the 3-sphere: w has either sign.
void rotation(Draw& d, Writer& w) {
  for (;;) {
    const double x = d.range(-1, 1), y = d.range(-1, 1), z = d.range(-1, 1), q = d.range(-1, 1);
    const double l2 = x * x + y * y + z * z + q * q;
    if (l2 < 0.01 || l2 > 1) continue;
    const double l = std::sqrt(l2);
    w.line("ROTATION", {x / l, y / l, z / l, q / l});
    return;
  }
}

enum class Style { flat, whitted, path };

void material(Draw& d, Writer& w, Style style) {
  if (style == Style::flat) return;
  const double m = d.unit();
  if (m < 0.25) {
    w.line("METALLIC");
  } else if (m < 0.5) {
    w.line("DIELECTRIC");
    w.line("IOR", {d.range(1.1, 2.0)});
  }
}

void primitive(Draw& d, Writer& w, Style style, bool triangles) {
  w.blank();
  w.line("NEW_PRIMITIVE");
  const double kind = d.unit();
  if (triangles && kind < 0.4) {
    const V3 a{d.range(-1.5, 1.5), d.range(-1.5, 1.5), d.range(-1.5, 1.5)};
    V3 b{d.range(-1.5, 1.5), d.range(-1.5, 1.5), d.range(-1.5, 1.5)};
    V3 c{d.range(-1.5, 1.5), d.range(-1.5, 1.5), d.range(-1.5, 1.5)};
    // Keep clear of zero area: nudge c off the line ab.
    const V3 n = cross(sub(b, a), sub(c, a));
    if (n.x * n.x + n.y * n.y + n.z * n.z < 0.05) c = {c.x + 1, c.y + 0.5, c.z - 0.75};
    w.line("TRIANGLE", {a.x, a.y, a.z, b.x, b.y, b.z, c.x, c.y, c.z});
  } else if (kind < 0.7) {
    w.line("ELLIPSOID", {d.range(0.3, 1.6), d.range(0.3, 1.6), d.range(0.3, 1.6)});
  } else {
    w.line("BOX", {d.range(0.3, 1.6), d.range(0.3, 1.6), d.range(0.3, 1.6)});
  }
  w.vec("POSITION", {d.range(-4, 4), d.range(-0.5, 4), d.range(-4, 4)});
  if (d.chance(0.8)) rotation(d, w);
  w.vec("COLOR", colour(d));
  material(d, w, style);
  if (style == Style::path && d.chance(0.25)) {
    const double s = d.range(1, 6);
    w.line("EMISSION", {s * d.unit(), s * d.unit(), s * d.unit()});
  }
}

void ground(Draw& d, Writer& w, Style style) {
  w.blank();
  w.line("NEW_PRIMITIVE");
  V3 n = direction(d);
  n = normalize({n.x * 0.25, 1.0, n.z * 0.25});
  w.vec("PLANE", n);
  w.vec("POSITION", {d.range(-0.5, 0.5), d.range(-1.5, -0.5), d.range(-0.5, 0.5)});
  w.vec("COLOR", colour(d));
  if (style != Style::flat && d.chance(0.2)) w.line("METALLIC");
}

void lights(Draw& d, Writer& w) {
  const int directional = d.integer(1, 2);
  const int point = d.integer(0, 3);
  for (int i = 0; i < directional; ++i) {
    w.blank();
    w.line("NEW_LIGHT");
    V3 dir = direction(d);
    dir.y = std::fabs(dir.y);
    w.vec("LIGHT_DIRECTION", normalize({dir.x, dir.y + 0.1, dir.z}));
    w.vec("LIGHT_INTENSITY", {d.range(0, 2), d.range(0, 2), d.range(0, 2)});
  }
  for (int i = 0; i < point; ++i) {
    w.blank();
    w.line("NEW_LIGHT");
    w.vec("LIGHT_POSITION", {d.range(-5, 5), d.range(0.5, 5), d.range(-5, 5)});
    w.vec("LIGHT_ATTENUATION", {d.range(0.5, 1), d.range(0, 0.1), d.range(0, 0.1)});
    w.vec("LIGHT_INTENSITY", {d.range(0, 2), d.range(0, 2), d.range(0, 2)});
  }
}

}  // namespace

bool random_scene_homework_supported(int homework) {
  return homework == 1 || homework == 2 || homework == 3 || homework == 5;
}

std::optional<std::string> random_scene(int homework, std::uint64_t seed) {
  if (!random_scene_homework_supported(homework)) return std::nullopt;
  Draw d(seed, homework);
  const Style style = homework == 1 ? Style::flat : homework == 2 ? Style::whitted : Style::path;
  Writer w(d, /*noisy=*/true);
  w.raw("# rt-random-scene v" + std::to_string(kRandomSceneVersion) + " homework " + std::to_string(homework) +
        " seed " + std::to_string(seed) + "\n");
  const int width = d.integer(320, 800);
  w.line("DIMENSIONS", {double(width), std::floor(width * d.range(0.6, 0.9))});
  if (style != Style::flat) w.line("RAY_DEPTH", {double(d.integer(3, 8))});
  if (style == Style::path) w.line("SAMPLES", {double(16 * d.integer(1, 4))});
  w.vec("BG_COLOR", style == Style::path ? V3{d.range(0, 0.3), d.range(0, 0.3), d.range(0, 0.3)} : colour(d));
  camera(d, w);
  if (style == Style::whitted) w.vec("AMBIENT_LIGHT", {d.range(0, 0.4), d.range(0, 0.4), d.range(0, 0.4)});
  if (style == Style::whitted) lights(d, w);
  if (d.chance(0.8)) ground(d, w, style);
  const int count = d.integer(3, 9);
  for (int i = 0; i < count; ++i) primitive(d, w, style, homework == 5);
  if (style == Style::path) {
    // At least one emitter, so the image is not black: a glowing ellipsoid.
    w.blank();
    w.line("NEW_PRIMITIVE");
    w.vec("ELLIPSOID", {d.range(0.3, 1), d.range(0.3, 1), d.range(0.3, 1)});
    w.vec("POSITION", {d.range(-3, 3), d.range(3, 6), d.range(-3, 3)});
    w.vec("COLOR", {1, 1, 1});
    const double s = d.range(3, 10);
    w.vec("EMISSION", {s, s, s});
  }
  return w.text();
}

}  // namespace rt::api
