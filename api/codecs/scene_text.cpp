#include "api/codecs/scene_text.h"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <initializer_list>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include <glm/geometric.hpp>

#include "api/codecs/nearest_name.h"
#include "api/codecs/number_format.h"
#include "api/codecs/scene_checks.h"
#include "core/integrators/integrator_traits.h"

namespace rt::api {

std::string describe(const SceneIssue& issue) {
  if (issue.scene_wide) return issue.message;
  if (!issue.pointer.empty() || issue.line == 0) {
    return (issue.pointer.empty() ? std::string("(root)") : issue.pointer) + ": " + issue.message;
  }
  return "line " + std::to_string(issue.line) + ": " + issue.message;
}

namespace {

constexpr std::size_t kMaxArgs = 12;  // more than any command takes (TRIANGLE: 9); the rest only counts
constexpr std::size_t kMaxErrors = 50;
constexpr std::size_t kMaxTypos = 64;  // unknown commands kept to explain a missing one
constexpr int kMaxDegenerateWarnings = 20;  // zero-area triangles named one by one; the rest summed up

struct Line {
  int number = 0;
  std::string_view command;
  std::array<std::string_view, kMaxArgs> args{};
  std::size_t argc = 0;  // may exceed kMaxArgs: extra arguments are counted, not kept
};

bool is_space(char c) { return c == ' ' || c == '\t' || c == '\r' || c == '\v' || c == '\f'; }

// A token starting with '#' starts a comment that runs to the end of the line
// (no number or command starts with '#'): "# note" and "COLOR 1 0 0 # red".
Line split(std::string_view s, int number) {
  Line l;
  l.number = number;
  std::size_t i = 0;
  bool first = true;
  while (i < s.size()) {
    while (i < s.size() && is_space(s[i])) ++i;
    if (i >= s.size() || s[i] == '#') break;
    const std::size_t b = i;
    while (i < s.size() && !is_space(s[i])) ++i;
    const std::string_view tok = s.substr(b, i - b);
    if (first) {
      l.command = tok;
      first = false;
    } else {
      if (l.argc < kMaxArgs) l.args[l.argc] = tok;
      ++l.argc;
    }
  }
  return l;
}

class TextDecoder {
 public:
  TextDecoder(std::string_view text, const DecodeOptions& o) : text_(text), opt_(o) {}

  SceneDecode run() {
    reserve_objects();
    int number = 0;
    std::size_t pos = 0;
    while ((pos < text_.size() || number == 0) && !stop_) {
      std::size_t nl = text_.find('\n', pos);
      if (nl == std::string_view::npos) nl = text_.size();
      ++number;
      const Line line = split(text_.substr(pos, nl - pos), number);
      if (!line.command.empty()) command(line);
      if (nl == text_.size()) break;
      pos = nl + 1;
    }
    if (!stop_) finish();
    if (out_.errors.empty()) out_.scene = std::move(scene_);
    return std::move(out_);
  }

 private:
  // A 200k-TRIANGLE scene would otherwise copy its objects some 18 times
  // as the vector grows: room for every NEW_PRIMITIVE (a cheap search), but
  // no more than the limits let through: the TRIANGLEs up to max_triangles
  // and max_objects others (10^6 BOX primitives reserve 10^5).
  static std::size_t occurrences(std::string_view text, std::string_view word, std::size_t cap) {
    std::size_t n = 0;
    for (std::size_t at = text.find(word); at != std::string_view::npos && n < cap; at = text.find(word, at + word.size())) {
      ++n;
    }
    return n;
  }

  void reserve_objects() {
    constexpr auto kCap = std::size_t{1} << 24;
    const auto limit = [](std::int64_t v) { return static_cast<std::size_t>(std::clamp<std::int64_t>(v, 0, kCap)); };
    const std::size_t primitives = occurrences(text_, "NEW_PRIMITIVE", kCap);
    const std::size_t triangles = occurrences(text_, "TRIANGLE", limit(opt_.limits.max_triangles));
    const std::size_t n = std::min(primitives, triangles + limit(opt_.limits.max_objects));
    scene_.objects.reserve(n);
    object_line_.reserve(n);
    object_shape_line_.reserve(n);
  }

  using Handler = void (TextDecoder::*)(const Line&);
  struct Command {
    std::string_view name;
    Handler handle;
  };
  // Every command of the format (SCENE.md §3), one row each; a new command is
  // one row here and one handler below.
  static std::span<const Command> commands();
  static std::span<const std::string_view> command_names();

  void command(const Line& l) {
    for (const Command& c : commands()) {
      if (c.name == l.command) return (this->*c.handle)(l);
    }
    unknown(l);
  }

  // ------------------------------------------------------------- reporting
  void error(int line, std::string msg, bool limit = false) {
    if (limit) {
      out_.over_limit = true;
      stop_ = true;  // counts over a limit stop reading: nothing more is allocated
    }
    out_.errors.push_back({line, {}, std::move(msg)});
    if (out_.errors.size() >= kMaxErrors) stop_ = true;
  }
  void warn(int line, std::string msg) { out_.warnings.push_back({line, {}, std::move(msg)}); }

  // A skippable problem: a warning when lenient, an error when strict.
  void lenient(int line, std::string msg, std::string_view what_skipped = "skipped") {
    if (opt_.strict) error(line, std::move(msg));
    else warn(line, std::move(msg) + " (" + std::string(what_skipped) + ")");
  }

  void unknown(const Line& l) {
    const std::string name(l.command.substr(0, 64));
    const auto near = nearest_name(l.command, command_names());
    std::string msg = "unknown command '" + name + "'";
    if (near) msg += ": did you mean " + std::string(*near) + "?";
    lenient(l.number, std::move(msg));
    if (near && typos_.size() < kMaxTypos) typos_.push_back({l.number, *near, name, false});
  }

  // Something required is missing (`missing` says what). If a mistyped
  // command after `from_line` looks like one of `names`, that line is the
  // mistake: one error there, listed before the others, replacing the
  // unknown-command report of the line. Otherwise the error is at `line`
  // (0: scene-wide, no line).
  void missing(std::initializer_list<std::string_view> names, int from_line, int line, const std::string& what) {
    for (Typo& t : typos_) {
      if (t.used || t.line <= from_line || std::find(names.begin(), names.end(), t.near) == names.end()) continue;
      t.used = true;
      auto& list = opt_.strict ? out_.errors : out_.warnings;
      for (auto it = list.begin(); it != list.end(); ++it) {
        if (it->line == t.line) {
          list.erase(it);
          break;
        }
      }
      out_.errors.insert(out_.errors.begin() + static_cast<std::ptrdiff_t>(explained_++),
                         {t.line, {}, "unknown command '" + t.name + "': did you mean " + std::string(t.near) +
                                          "? (" + what + ")"});
      if (out_.errors.size() >= kMaxErrors) stop_ = true;
      return;
    }
    if (line > 0) error(line, what);
    else {
      out_.errors.push_back({0, {}, what, true});
      if (out_.errors.size() >= kMaxErrors) stop_ = true;
    }
  }

  // ------------------------------------------------------------- arguments
  // The hot path of a 200k-TRIANGLE scene: no allocation unless the number is bad.
  std::optional<double> number(const Line& l, std::size_t i) {
    std::string_view s = l.args[i];
    if (!s.empty() && s[0] == '+') s.remove_prefix(1);
    double v = 0.0;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    const auto what = [&] {
      return std::string(l.command) + " argument " + std::to_string(i + 1) + " '" + std::string(l.args[i]) + "'";
    };
    if (ec == std::errc::result_out_of_range) {
      error(l.number, what() + " is out of range");
      return std::nullopt;
    }
    if (ec != std::errc() || ptr != s.data() + s.size() || s.empty()) {
      error(l.number, what() + " is not a number");
      return std::nullopt;
    }
    if (!(std::fabs(v) <= checks::kFloatMax)) {
      error(l.number, what() + " " + checks::finite_float(v));
      return std::nullopt;
    }
    return v;
  }

  // Parses exactly n numbers; false (with an error reported) if any is bad.
  template <std::size_t N>
  bool numbers(const Line& l, std::array<double, N>& out) {
    if (l.argc < N) {
      error(l.number, std::string(l.command) + " needs " + std::to_string(N) + " argument" +
                          (N == 1 ? "" : "s") + ", got " + std::to_string(l.argc));
      return false;
    }
    if (l.argc > N) {
      lenient(l.number, std::string(l.command) + " takes " + std::to_string(N) + " argument" +
                            (N == 1 ? "" : "s") + ", got " + std::to_string(l.argc),
              "the extra skipped");
      if (opt_.strict) return false;
    }
    bool ok = true;
    for (std::size_t i = 0; i < N; ++i) {
      const auto v = number(l, i);
      if (!v) ok = false;
      else out[i] = *v;
    }
    return ok;
  }

  void no_arguments(const Line& l) {
    if (l.argc > 0) lenient(l.number, std::string(l.command) + " takes no arguments", "the extra skipped");
  }

  bool vec3(const Line& l, glm::vec3& v) {
    std::array<double, 3> a{};
    if (!numbers(l, a)) return false;
    v = glm::vec3(static_cast<float>(a[0]), static_cast<float>(a[1]), static_cast<float>(a[2]));
    return true;
  }

  bool nonzero_vec3(const Line& l, glm::vec3& v) {
    glm::vec3 t;
    if (!vec3(l, t)) return false;
    if (!checks::nonzero(t)) {
      error(l.number, std::string(l.command) + " must not be a zero-length vector");
      return false;
    }
    v = t;
    return true;
  }

  bool positive_vec3(const Line& l, glm::vec3& v) {
    glm::vec3 t;
    if (!vec3(l, t)) return false;
    if (!(t.x > 0.0f && t.y > 0.0f && t.z > 0.0f)) {
      error(l.number, std::string(l.command) + " sizes must all be greater than 0");
      return false;
    }
    v = t;
    return true;
  }

  // An integer count in [1, limit]; a value over the limit is an over-limit error.
  bool count(const Line& l, std::int64_t limit, int& out) {
    std::array<double, 1> a{};
    if (!numbers(l, a)) return false;
    const std::string e = checks::integer_in(a[0], 1, limit);
    if (!e.empty()) {
      error(l.number, std::string(l.command) + " " + e, e.find("limit") != std::string::npos);
      return false;
    }
    out = static_cast<int>(a[0]);
    return true;
  }

  Object* object(const Line& l) {
    if (scene_.objects.empty()) {
      error(l.number, std::string(l.command) + " before any NEW_PRIMITIVE");
      return nullptr;
    }
    return &scene_.objects.back();
  }

  Light* light(const Line& l) {
    if (scene_.lights.empty()) {
      error(l.number, std::string(l.command) + " before any NEW_LIGHT");
      return nullptr;
    }
    return &scene_.lights.back();
  }

  // ------------------------------------------------------- scene commands
  void dimensions(const Line& l) {
    have_dimensions_ = true;  // even when its values are refused below: that error says enough
    std::array<double, 2> a{};
    if (!numbers(l, a)) return;
    const std::string ew = checks::integer_in(a[0], 1, opt_.limits.max_width);
    const std::string eh = checks::integer_in(a[1], 1, opt_.limits.max_height);
    if (!ew.empty()) return error(l.number, "DIMENSIONS width " + ew, ew.find("limit") != std::string::npos);
    if (!eh.empty()) return error(l.number, "DIMENSIONS height " + eh, eh.find("limit") != std::string::npos);
    if (a[0] * a[1] > static_cast<double>(opt_.limits.max_pixels)) {
      return error(l.number, "DIMENSIONS " + std::to_string(static_cast<long long>(a[0])) + "x" +
                                 std::to_string(static_cast<long long>(a[1])) + " exceeds the limit of " +
                                 std::to_string(opt_.limits.max_pixels) + " pixels",
                   true);
    }
    scene_.width = static_cast<int>(a[0]);
    scene_.height = static_cast<int>(a[1]);
  }

  void bg_color(const Line& l) { vec3(l, scene_.background); }

  void ray_depth(const Line& l) {
    whitted_hint_ = true;
    count(l, opt_.limits.max_ray_depth, scene_.ray_depth);
  }

  void ambient_light(const Line& l) {
    whitted_hint_ = true;
    light_hint_ = true;
    vec3(l, scene_.ambient);
  }

  void samples(const Line& l) {
    path_hint_ = true;
    count(l, opt_.limits.max_samples, scene_.samples);
  }

  // Each camera command is marked seen even when its value is refused: that
  // error was reported on its own line already.
  void camera_position(const Line& l) {
    cam_[0] = true;
    vec3(l, scene_.camera.position);
  }
  void camera_right(const Line& l) {
    cam_[1] = true;
    nonzero_vec3(l, scene_.camera.right);
  }
  void camera_up(const Line& l) {
    cam_[2] = true;
    nonzero_vec3(l, scene_.camera.up);
  }
  void camera_forward(const Line& l) {
    cam_[3] = true;
    nonzero_vec3(l, scene_.camera.forward);
  }
  void camera_fov_x(const Line& l) {
    cam_[4] = true;
    std::array<double, 1> a{};
    if (!numbers(l, a)) return;
    if (std::string e = checks::fov(a[0]); !e.empty()) return error(l.number, "CAMERA_FOV_X " + e);
    scene_.camera.fov_x = static_cast<float>(a[0]);
  }

  // ------------------------------------------------------ object commands
  // TRIANGLE primitives count against max_triangles, every other shape
  // against max_objects (SceneLimits). A NEW_PRIMITIVE does not say which it
  // is, so past max_objects it is kept pending until its shape command
  // decides; the error is still at its NEW_PRIMITIVE line. The objects held
  // never exceed the two limits together (the cap below).
  void new_primitive(const Line& l) {
    no_arguments(l);
    close_object();
    if (stop_) return;
    // Every primitive held is counted against one limit when its shape
    // arrives, so at most one more than both together is ever held.
    if (static_cast<std::int64_t>(scene_.objects.size()) > opt_.limits.max_objects + opt_.limits.max_triangles) {
      return error(l.number,
                   "more than " + std::to_string(opt_.limits.max_objects) + " primitives and " +
                       std::to_string(opt_.limits.max_triangles) + " triangles (the limits)",
                   true);
    }
    scene_.objects.emplace_back();
    object_line_.push_back(l.number);
    object_shape_line_.push_back(0);
    object_color_.push_back(false);
    degenerate_line_ = 0;
    counted_ = 0;
  }

  // Counts the primitive's shape (the first shape command that succeeds;
  // a second one replaces it) against its limit.
  bool count_shape(ShapeType type) {
    const int kind = type == ShapeType::triangle ? 2 : 1;
    if (counted_ == 2) --triangles_;  // a replaced shape: its count moves to the new kind
    if (counted_ == 1) --analytic_;
    counted_ = 0;
    if (kind == 2 && ++triangles_ > opt_.limits.max_triangles) {
      error(object_line_.back(), "more than " + std::to_string(opt_.limits.max_triangles) + " triangles (the limit)",
            true);
      return false;
    }
    if (kind == 1 && ++analytic_ > opt_.limits.max_objects) {
      error(object_line_.back(), "more than " + std::to_string(opt_.limits.max_objects) + " primitives (the limit)",
            true);
      return false;
    }
    counted_ = kind;
    return true;
  }

  void shape(const Line& l, ShapeType type) {
    Object* o = object(l);
    if (o == nullptr) return;
    glm::vec3 v;
    const bool ok = type == ShapeType::plane ? nonzero_vec3(l, v) : positive_vec3(l, v);
    if (!ok) {
      if (object_shape_line_.back() == 0) object_shape_line_.back() = l.number;  // reported here already
      return;
    }
    if (!set_shape(l, type)) return;
    o->shape = type;
    o->size = v;  // a plane's normal is normalised when the render is prepared
  }

  // Common to every shape command that parsed: the limit, the replaced-shape
  // warning, and the shape line. False when over the limit.
  bool set_shape(const Line& l, ShapeType type) {
    if (!count_shape(type)) return false;
    if (object_shape_line_.back() != 0) {
      warn(l.number, "a second shape for the primitive of line " + std::to_string(object_line_.back()) +
                         " replaces the first");
    }
    object_shape_line_.back() = l.number;
    degenerate_line_ = 0;
    return true;
  }

  // TRIANGLE x1 y1 z1 x2 y2 z2 x3 y3 z3 (SCENE.md §5): object-space A, B, C.
  // Zero area (the cross product that is its normal is 0 or overflows, as
  // floats) would never be hit: lenient reading drops the primitive with a
  // warning, strict refuses it.
  void triangle(const Line& l) {
    Object* o = object(l);
    if (o == nullptr) return;
    std::array<double, 9> a{};
    if (!numbers(l, a)) {
      if (object_shape_line_.back() == 0) object_shape_line_.back() = l.number;  // reported here already
      return;
    }
    std::array<glm::vec3, 3> v;
    for (std::size_t k = 0; k < 3; ++k) {
      v[k] = glm::vec3(static_cast<float>(a[3 * k]), static_cast<float>(a[3 * k + 1]), static_cast<float>(a[3 * k + 2]));
    }
    const bool degenerate = checks::zero_area(v[0], v[1], v[2]);
    if (degenerate && opt_.strict) {
      if (object_shape_line_.back() == 0) object_shape_line_.back() = l.number;
      return error(l.number, "TRIANGLE has zero area (its vertices are on one line)");
    }
    if (!set_shape(l, ShapeType::triangle)) return;
    o->shape = ShapeType::triangle;
    o->vertices = v;
    if (degenerate) degenerate_line_ = l.number;  // dropped when the primitive closes
  }

  void plane(const Line& l) { shape(l, ShapeType::plane); }
  void ellipsoid(const Line& l) { shape(l, ShapeType::ellipsoid); }
  void box(const Line& l) { shape(l, ShapeType::box); }

  void position(const Line& l) {
    if (Object* o = object(l)) vec3(l, o->position);
  }

  void rotation(const Line& l) {
    Object* o = object(l);
    if (o == nullptr) return;
    std::array<double, 4> a{};
    if (!numbers(l, a)) return;
    const glm::quat q(static_cast<float>(a[3]), static_cast<float>(a[0]), static_cast<float>(a[1]),
                      static_cast<float>(a[2]));
    if (q.x == 0.0f && q.y == 0.0f && q.z == 0.0f && q.w == 0.0f) {
      return error(l.number, "ROTATION must not be a zero quaternion");
    }
    o->rotation = q;  // normalised when the render is prepared
  }

  void color(const Line& l) {
    if (Object* o = object(l)) {
      vec3(l, o->color);
      object_color_.back() = true;
    }
  }

  void emission(const Line& l) {
    path_hint_ = true;
    if (Object* o = object(l)) vec3(l, o->emission);
  }

  void material(const Line& l, Material m) {
    Object* o = object(l);
    if (o == nullptr) return;
    no_arguments(l);
    o->material = m;
  }
  void metallic(const Line& l) { material(l, Material::metallic); }
  void dielectric(const Line& l) { material(l, Material::dielectric); }

  void ior(const Line& l) {
    Object* o = object(l);
    if (o == nullptr) return;
    std::array<double, 1> a{};
    if (!numbers(l, a)) return;
    if (std::string e = checks::positive(a[0]); !e.empty()) return error(l.number, "IOR " + e);
    o->ior = static_cast<float>(a[0]);
  }

  // ------------------------------------------------------- light commands
  void new_light(const Line& l) {
    whitted_hint_ = true;
    light_hint_ = true;
    no_arguments(l);
    close_light();
    if (static_cast<std::int64_t>(scene_.lights.size()) >= opt_.limits.max_lights) {
      return error(l.number, "more than " + std::to_string(opt_.limits.max_lights) + " lights (the limit)", true);
    }
    scene_.lights.emplace_back();
    light_line_ = l.number;
    light_kind_ = false;
    light_intensity_ = false;
  }

  void light_intensity(const Line& l) {
    if (Light* li = light(l)) {
      light_intensity_ = true;  // seen, even if refused: one error per mistake
      vec3(l, li->intensity);
    }
  }

  void light_direction(const Line& l) {
    Light* li = light(l);
    if (li == nullptr) return;
    light_kind_ = true;
    glm::vec3 d;
    if (!nonzero_vec3(l, d)) return;
    li->type = LightType::directional;
    li->direction = d;  // normalised when the render is prepared
  }

  void light_position(const Line& l) {
    Light* li = light(l);
    if (li == nullptr) return;
    light_kind_ = true;
    if (!vec3(l, li->position)) return;
    li->type = LightType::point;
  }

  void light_attenuation(const Line& l) {
    Light* li = light(l);
    if (li == nullptr) return;
    glm::vec3 a;
    if (!vec3(l, a)) return;
    if (a.x < 0.0f || a.y < 0.0f || a.z < 0.0f || !checks::nonzero(a)) {
      return error(l.number, "LIGHT_ATTENUATION must be non-negative and not all zero");
    }
    li->attenuation = a;
  }

  // ------------------------------------------------- what must be present
  // A primitive or light lacking a command is an error at its NEW_ line.
  void close_object() {
    if (!scene_.objects.empty() && object_shape_line_.back() == 0 && counted_ == 0 &&
        analytic_ >= opt_.limits.max_objects) {
      // Shapeless past the object limit: the limit is what it breaks first.
      return error(object_line_.back(), "more than " + std::to_string(opt_.limits.max_objects) + " primitives (the limit)",
                   true);
    }
    if (!scene_.objects.empty() && object_shape_line_.back() == 0) {
      missing({"PLANE", "ELLIPSOID", "BOX", "TRIANGLE"}, object_line_.back(), object_line_.back(),
              "NEW_PRIMITIVE has no shape (PLANE, ELLIPSOID, BOX or TRIANGLE)");
    }
    if (degenerate_line_ != 0) drop_degenerate();
  }

  // Lenient: the zero-area triangle of the last primitive leaves the scene.
  void drop_degenerate() {
    if (++degenerate_ <= kMaxDegenerateWarnings) {
      warn(degenerate_line_, "TRIANGLE has zero area (its vertices are on one line): the primitive of line " +
                                 std::to_string(object_line_.back()) + " is dropped");
    } else {
      if (degenerate_first_ == 0) degenerate_first_ = degenerate_line_;
      degenerate_last_ = degenerate_line_;
    }
    --triangles_;
    scene_.objects.pop_back();
    object_line_.pop_back();
    object_shape_line_.pop_back();
    object_color_.pop_back();
    degenerate_line_ = 0;
  }

  void close_light() {
    if (scene_.lights.empty()) return;
    if (!light_kind_) {
      missing({"LIGHT_DIRECTION", "LIGHT_POSITION"}, light_line_, light_line_,
              "NEW_LIGHT has neither LIGHT_DIRECTION nor LIGHT_POSITION");
    }
    if (!light_intensity_) missing({"LIGHT_INTENSITY"}, light_line_, light_line_, "NEW_LIGHT has no LIGHT_INTENSITY");
  }

  // A scene-wide command the scene lacks has no line to point at (the last
  // line would blame an innocent command), unless a typo explains it.
  void finish() {
    close_object();
    close_light();
    if (degenerate_ > kMaxDegenerateWarnings) {
      warn(degenerate_first_, std::to_string(degenerate_ - kMaxDegenerateWarnings) +
                                  " more zero-area TRIANGLE primitives dropped, from this line to line " +
                                  std::to_string(degenerate_last_));
    }
    if (!have_dimensions_) missing({"DIMENSIONS"}, 0, 0, "the scene has no DIMENSIONS");
    static constexpr std::string_view kCam[] = {"CAMERA_POSITION", "CAMERA_RIGHT", "CAMERA_UP", "CAMERA_FORWARD",
                                                "CAMERA_FOV_X"};
    for (std::size_t i = 0; i < cam_.size(); ++i) {
      if (!cam_[i]) missing({kCam[i]}, 0, 0, "the scene has no " + std::string(kCam[i]));
    }
    // SCENE.md §8 before §1: homework 3's commands without homework 2's lights.
    if (path_hint_ && !light_hint_) scene_.integrator = Integrator::path;
    else scene_.integrator = whitted_hint_ ? Integrator::whitted : Integrator::flat;
    // Under an integrator lit by emission (path) a primitive without COLOR
    // is black, as the course's renderer has it: practice3_3's light has no
    // COLOR, and its reference matches a black one (block-MAD 0.89 at 256
    // samples) and not a white one (3.19, every region 2-5 units too bright).
    if (traits(scene_.integrator).emission) {
      for (std::size_t i = 0; i < scene_.objects.size(); ++i) {
        if (!object_color_[i]) scene_.objects[i].color = glm::vec3(0.0f);
      }
    }
  }

  struct Typo {
    int line;
    std::string_view near;  // the known command it looks like (a row of commands())
    std::string name;       // as written, at most 64 characters
    bool used;              // already explains a missing command
  };

  std::string_view text_;
  const DecodeOptions& opt_;
  Scene scene_;
  SceneDecode out_;
  bool stop_ = false;
  bool have_dimensions_ = false;
  bool whitted_hint_ = false;  // RAY_DEPTH, AMBIENT_LIGHT or NEW_LIGHT seen
  bool light_hint_ = false;    // AMBIENT_LIGHT or NEW_LIGHT seen
  bool path_hint_ = false;     // SAMPLES or EMISSION seen
  std::array<bool, 5> cam_{};  // CAMERA_POSITION, _RIGHT, _UP, _FORWARD, _FOV_X seen
  std::vector<int> object_line_;        // NEW_PRIMITIVE line of each object
  std::vector<int> object_shape_line_;  // its shape command's line, 0 = none yet
  std::vector<bool> object_color_;      // whether it has a COLOR
  std::int64_t analytic_ = 0;   // primitives with a shape other than TRIANGLE (max_objects)
  std::int64_t triangles_ = 0;  // TRIANGLE primitives (max_triangles)
  int counted_ = 0;              // the last primitive's shape counted as: 0 nothing yet, 1 analytic, 2 triangle
  int degenerate_line_ = 0;      // the last primitive is a zero-area TRIANGLE of this line (lenient)
  int degenerate_ = 0;           // zero-area triangles dropped
  int degenerate_first_ = 0;     // lines of the first and last of those past kMaxDegenerateWarnings
  int degenerate_last_ = 0;
  int light_line_ = 0;
  bool light_kind_ = false;
  bool light_intensity_ = false;
  std::vector<Typo> typos_;     // unknown commands close to a known one, at most kMaxTypos
  std::size_t explained_ = 0;   // errors at the front of out_.errors that a typo explains
};

std::span<const TextDecoder::Command> TextDecoder::commands() {
  static constexpr Command kTable[] = {
      {"DIMENSIONS", &TextDecoder::dimensions},
      {"BG_COLOR", &TextDecoder::bg_color},
      {"RAY_DEPTH", &TextDecoder::ray_depth},
      {"AMBIENT_LIGHT", &TextDecoder::ambient_light},
      {"SAMPLES", &TextDecoder::samples},
      {"CAMERA_POSITION", &TextDecoder::camera_position},
      {"CAMERA_RIGHT", &TextDecoder::camera_right},
      {"CAMERA_UP", &TextDecoder::camera_up},
      {"CAMERA_FORWARD", &TextDecoder::camera_forward},
      {"CAMERA_FOV_X", &TextDecoder::camera_fov_x},
      {"NEW_PRIMITIVE", &TextDecoder::new_primitive},
      {"PLANE", &TextDecoder::plane},
      {"ELLIPSOID", &TextDecoder::ellipsoid},
      {"BOX", &TextDecoder::box},
      {"TRIANGLE", &TextDecoder::triangle},
      {"POSITION", &TextDecoder::position},
      {"ROTATION", &TextDecoder::rotation},
      {"COLOR", &TextDecoder::color},
      {"EMISSION", &TextDecoder::emission},
      {"METALLIC", &TextDecoder::metallic},
      {"DIELECTRIC", &TextDecoder::dielectric},
      {"IOR", &TextDecoder::ior},
      {"NEW_LIGHT", &TextDecoder::new_light},
      {"LIGHT_INTENSITY", &TextDecoder::light_intensity},
      {"LIGHT_DIRECTION", &TextDecoder::light_direction},
      {"LIGHT_POSITION", &TextDecoder::light_position},
      {"LIGHT_ATTENUATION", &TextDecoder::light_attenuation},
  };
  return kTable;
}

std::span<const std::string_view> TextDecoder::command_names() {
  static const std::vector<std::string_view> names = [] {
    std::vector<std::string_view> v;
    for (const Command& c : commands()) v.push_back(c.name);
    return v;
  }();
  return names;
}

}  // namespace

SceneDecode decode_text_scene(std::string_view text, const DecodeOptions& options) {
  return TextDecoder(text, options).run();
}

namespace {
std::string v3(const glm::vec3& v) {
  return format_float(v.x) + " " + format_float(v.y) + " " + format_float(v.z);
}

// POSITION .. IOR of a primitive, as the decoder reads them back.
void properties(std::string& o, const Object& ob, Integrator integrator) {
  o += "POSITION " + v3(ob.position) + "\n";
  const glm::quat& q = ob.rotation;
  o += "ROTATION " + format_float(q.x) + " " + format_float(q.y) + " " + format_float(q.z) + " " +
       format_float(q.w) + "\n";
  o += "COLOR " + v3(ob.color) + "\n";
  // EMISSION where the integrator reads it, and where the AMBIENT_LIGHT
  // written keeps it from implying path (whitted keeps it for the round trip).
  const IntegratorTraits& t = traits(integrator);
  if ((t.emission || t.ambient) && ob.emission != glm::vec3(0.0f)) o += "EMISSION " + v3(ob.emission) + "\n";
  if (ob.material == Material::metallic) o += "METALLIC\n";
  if (ob.material == Material::dielectric) o += "DIELECTRIC\n";
  // IOR is kept on any material (the decoder reads it anywhere), so the
  // round trip gives the same Scene; the default is left out for non-dielectrics.
  if (ob.material == Material::dielectric || ob.ior != Object{}.ior) o += "IOR " + format_float(ob.ior) + "\n";
}

// The text format has no mesh: each of its triangles becomes a TRIANGLE
// primitive with the object's placement, the mesh's linear part applied to
// its vertices (in float: so a mesh with a linear part other than the
// identity does not round-trip exactly) and its smooth normals dropped. A
// zero-area triangle is left out (the decoder would drop it).
void mesh_as_triangles(std::string& o, const Object& ob, const Mesh& m, Integrator integrator) {
  const bool identity = ob.linear == glm::mat3(1.0f);
  for (std::size_t t = 0; t + 2 < m.indices.size(); t += 3) {
    std::array<glm::vec3, 3> v;
    bool in_range = true;
    for (std::size_t k = 0; k < 3; ++k) {
      const std::uint32_t i = m.indices[t + k];
      in_range = in_range && i < m.positions.size();
      if (in_range) v[k] = identity ? m.positions[i] : ob.linear * m.positions[i];
    }
    if (!in_range || checks::zero_area(v[0], v[1], v[2])) continue;
    o += "\nNEW_PRIMITIVE\nTRIANGLE " + v3(v[0]) + " " + v3(v[1]) + " " + v3(v[2]) + "\n";
    properties(o, ob, integrator);
  }
}

}  // namespace

std::string encode_text_scene(const Scene& s) {
  std::string o;
  o += "DIMENSIONS " + std::to_string(s.width) + " " + std::to_string(s.height) + "\n";
  o += "BG_COLOR " + v3(s.background) + "\n";
  // The integrator is implied by the commands (SCENE.md §1, §8): a path
  // scene writes SAMPLES and no AMBIENT_LIGHT (nor lights, which it ignores);
  // a flat one, neither SAMPLES nor EMISSION (the text cannot say "flat with
  // samples": that is the one JSON scene the text cannot hold).
  // SAMPLES implies path unless a light command (the AMBIENT_LIGHT written
  // for an integrator with ambient light) says otherwise.
  const IntegratorTraits& t = traits(s.integrator);
  if (t.ray_depth) o += "RAY_DEPTH " + std::to_string(s.ray_depth) + "\n";
  if (t.ambient) o += "AMBIENT_LIGHT " + v3(s.ambient) + "\n";
  if (t.noisy || (t.ambient && s.samples != 1)) {
    o += "SAMPLES " + std::to_string(s.samples) + "\n";
  }
  o += "CAMERA_POSITION " + v3(s.camera.position) + "\n";
  o += "CAMERA_RIGHT " + v3(s.camera.right) + "\n";
  o += "CAMERA_UP " + v3(s.camera.up) + "\n";
  o += "CAMERA_FORWARD " + v3(s.camera.forward) + "\n";
  o += "CAMERA_FOV_X " + format_float(s.camera.fov_x) + "\n";
  for (const Light& l : s.lights) {
    if (t.emission && !t.lights) break;  // lit by emission alone: a NEW_LIGHT would imply whitted
    o += "\nNEW_LIGHT\n";
    o += "LIGHT_INTENSITY " + v3(l.intensity) + "\n";
    if (l.type == LightType::directional) {
      o += "LIGHT_DIRECTION " + v3(l.direction) + "\n";
    } else {
      o += "LIGHT_POSITION " + v3(l.position) + "\n";
      o += "LIGHT_ATTENUATION " + v3(l.attenuation) + "\n";
    }
  }
  for (const Object& ob : s.objects) {
    if (ob.shape == ShapeType::mesh) {
      if (ob.mesh < s.meshes.size() && s.meshes[ob.mesh]) mesh_as_triangles(o, ob, *s.meshes[ob.mesh], s.integrator);
      continue;
    }
    o += "\nNEW_PRIMITIVE\n";
    if (ob.shape == ShapeType::triangle) {
      o += "TRIANGLE " + v3(ob.vertices[0]) + " " + v3(ob.vertices[1]) + " " + v3(ob.vertices[2]) + "\n";
    } else {
      o += (ob.shape == ShapeType::plane ? "PLANE " : ob.shape == ShapeType::ellipsoid ? "ELLIPSOID " : "BOX ") +
           v3(ob.size) + "\n";
    }
    properties(o, ob, s.integrator);
  }
  return o;
}

}  // namespace rt::api
