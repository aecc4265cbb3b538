#include "api/scene_json.h"

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <cmath>
#include <initializer_list>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "api/scene_checks.h"
#include "core/integrator_name.h"

namespace rt::api {

using nlohmann::json;

namespace {

// RFC 6901 escaping of one reference token.
std::string escape_token(std::string_view k) {
  std::string out;
  for (char c : k) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

// Maximum nesting of [ and { outside strings; stops counting past `cap`.
int nesting_depth(std::string_view s, int cap) {
  int depth = 0, max_depth = 0;
  bool in_string = false, escaped = false;
  for (char c : s) {
    if (in_string) {
      if (escaped) escaped = false;
      else if (c == '\\') escaped = true;
      else if (c == '"') in_string = false;
      continue;
    }
    if (c == '"') in_string = true;
    else if (c == '[' || c == '{') {
      max_depth = std::max(max_depth, ++depth);
      if (max_depth > cap) return max_depth;
    } else if (c == ']' || c == '}') --depth;
  }
  return max_depth;
}

// Follows the path of a SAX parse, so that a value the parser itself refuses
// (a number overflowing a double, which nlohmann reports as out_of_range
// rather than as a parse error) can still be named by its JSON Pointer.
class PointerTracker final : public nlohmann::json_sax<json> {
 public:
  // Where the parse stopped, or nullopt if it did not.
  [[nodiscard]] const std::optional<std::string>& failed_at() const { return failed_at_; }

  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(number_integer_t) override { return value(); }
  bool number_unsigned(number_unsigned_t) override { return value(); }
  bool number_float(number_float_t, const string_t&) override { return value(); }
  bool string(string_t&) override { return value(); }
  bool binary(binary_t&) override { return value(); }
  bool start_object(std::size_t) override {
    stack_.push_back({false, 0, {}});
    return true;
  }
  bool key(string_t& k) override {
    stack_.back().key = k;
    return true;
  }
  bool end_object() override {
    stack_.pop_back();
    return value();
  }
  bool start_array(std::size_t) override {
    stack_.push_back({true, 0, {}});
    return true;
  }
  bool end_array() override {
    stack_.pop_back();
    return value();
  }
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override {
    std::string p;
    for (const Level& l : stack_) {
      p += '/';
      p += l.array ? std::to_string(l.index) : escape_token(l.key);
    }
    failed_at_ = std::move(p);
    return false;
  }

 private:
  struct Level {
    bool array;
    std::size_t index;  // array: elements completed so far = index of the current one
    std::string key;    // object: the current key
  };
  bool value() {
    if (!stack_.empty() && stack_.back().array) ++stack_.back().index;
    return true;
  }
  std::vector<Level> stack_;
  std::optional<std::string> failed_at_;
};

// Counts, before anything is built, what only a scene over its limits has:
// more elements in the top-level "objects" or "lights" array than allowed,
// or more arrays and objects anywhere than such a scene could hold.
// json::parse() would otherwise build every one of 10^6 objects (half a
// gigabyte, seconds) only for the decoder to refuse them.
class LimitScan final : public nlohmann::json_sax<json> {
 public:
  LimitScan(std::int64_t max_objects, std::int64_t max_lights)
      : max_objects_(max_objects),
        max_lights_(max_lights),
        // An object is at most one JSON object and four arrays; a light, one and three.
        max_containers_(saturating_add(saturating_mul(max_objects, 5), saturating_mul(max_lights, 4)) + 64) {}

  // The limit the scan stopped at: (JSON Pointer, message).
  std::optional<std::pair<std::string, std::string>> over;

  bool null() override { return value(); }
  bool boolean(bool) override { return value(); }
  bool number_integer(number_integer_t) override { return value(); }
  bool number_unsigned(number_unsigned_t) override { return value(); }
  bool number_float(number_float_t, const string_t&) override { return value(); }
  bool string(string_t&) override { return value(); }
  bool binary(binary_t&) override { return value(); }
  bool start_object(std::size_t) override { return open(false); }
  bool end_object() override { return close(); }
  bool start_array(std::size_t) override { return open(true); }
  bool end_array() override { return close(); }
  bool key(string_t& k) override {
    if (depth_ == 1) root_key_ = k.substr(0, 64);
    return true;
  }
  // Syntax errors are left to json::parse(), which names them.
  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception&) override { return false; }

 private:
  static std::int64_t saturating_mul(std::int64_t a, std::int64_t k) {  // a >= 0, k > 0
    return a > (std::int64_t{1} << 58) / k ? std::int64_t{1} << 58 : a * k;
  }
  static std::int64_t saturating_add(std::int64_t a, std::int64_t b) {
    return std::min(a + b, std::int64_t{1} << 59);  // both at most 2^58: no overflow
  }

  bool open(bool array) {
    if (!value()) return false;  // a container is also an element of its parent
    ++depth_;
    if (++containers_ > max_containers_) {
      over.emplace("", "more than " + std::to_string(max_containers_) +
                           " arrays and objects, more than any scene within the limits has");
      return false;
    }
    if (depth_ == 2) {
      counting_ = !array ? 0 : root_key_ == "objects" ? 1 : root_key_ == "lights" ? 2 : 0;
      count_ = 0;
    }
    return true;
  }
  bool close() {
    if (depth_ == 2) counting_ = 0;
    --depth_;
    return true;
  }
  bool value() {
    if (depth_ != 2 || counting_ == 0) return true;
    const std::int64_t limit = counting_ == 1 ? max_objects_ : max_lights_;
    if (++count_ <= limit) return true;
    over.emplace("/" + root_key_, "more than " + std::to_string(limit) + " " + root_key_ + " (the limit)");
    return false;
  }

  std::int64_t max_objects_, max_lights_, max_containers_;
  std::int64_t containers_ = 0;
  int depth_ = 0;
  std::string root_key_;
  int counting_ = 0;  // in the top-level array of: 1 objects, 2 lights
  std::int64_t count_ = 0;
};

class JsonDecoder {
 public:
  explicit JsonDecoder(const DecodeOptions& o) : opt_(o) {}

  SceneDecode run(std::string_view text) {
    if (nesting_depth(text, kMaxJsonDepth) > kMaxJsonDepth) {
      error("", "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
      return std::move(out_);
    }
    LimitScan scan(opt_.limits.max_objects, opt_.limits.max_lights);
    json::sax_parse(text.begin(), text.end(), &scan);
    if (scan.over) {
      error(scan.over->first, scan.over->second, true);
      return std::move(out_);
    }
    json doc;
    try {
      doc = json::parse(text.begin(), text.end());
    } catch (const json::parse_error& e) {
      error("", "invalid JSON at byte " + std::to_string(e.byte) + ": " + short_what(e.what()));
      return std::move(out_);
    } catch (const json::exception& e) {
      // Valid syntax the parser still refuses: a number beyond double range
      // (1e400). A second, tracking parse finds which value it was.
      PointerTracker tracker;
      json::sax_parse(text.begin(), text.end(), &tracker);
      error(tracker.failed_at().value_or(""), short_what(e.what()));
      return std::move(out_);
    }
    scene(doc);
    if (out_.errors.empty()) out_.scene = std::move(scene_);
    return std::move(out_);
  }

 private:
  static std::string short_what(const char* what) {
    std::string s(what);
    // "[json.exception.parse_error.101] parse error at line 1, column 2: syntax error ..." -> the reason;
    // "[json.exception.out_of_range.406] number overflow parsing '1e400'" -> after the tag.
    if (const auto p = s.find(": "); p != std::string::npos) return s.substr(p + 2);
    if (const auto p = s.find("] "); p != std::string::npos) return s.substr(p + 2);
    return s;
  }

  void error(std::string pointer, std::string msg, bool limit = false) {
    if (limit) out_.over_limit = true;
    out_.errors.push_back({0, std::move(pointer), std::move(msg)});
  }

  // Object keys must come from `allowed`; anything else is named as an error.
  bool object(const json& j, const std::string& ptr, std::initializer_list<std::string_view> allowed) {
    if (!j.is_object()) {
      error(ptr, std::string("must be an object, not ") + j.type_name());
      return false;
    }
    for (const auto& [k, v] : j.items()) {
      bool known = false;
      for (auto a : allowed) known = known || a == k;
      if (!known) error(ptr + "/" + escape_token(k), "unknown key '" + k.substr(0, 64) + "'");
    }
    return true;
  }

  const json* field(const json& j, std::string_view key) {
    const auto it = j.find(key);
    return it == j.end() ? nullptr : &*it;
  }

  std::optional<double> num(const json& j, const std::string& ptr) {
    if (!j.is_number()) {
      error(ptr, std::string("must be a number, not ") + j.type_name());
      return std::nullopt;
    }
    const double v = j.get<double>();
    if (std::string why = checks::finite_float(v); !why.empty()) {
      error(ptr, why);
      return std::nullopt;
    }
    return v;
  }

  std::optional<glm::vec3> vec3(const json& j, const std::string& ptr) {
    if (!j.is_array() || j.size() != 3) {
      error(ptr, "must be an array of 3 numbers");
      return std::nullopt;
    }
    glm::vec3 v;
    bool ok = true;
    for (int i = 0; i < 3; ++i) {
      const auto x = num(j[i], ptr + "/" + std::to_string(i));
      if (x) v[i] = static_cast<float>(*x);
      else ok = false;
    }
    if (!ok) return std::nullopt;
    return v;
  }

  // Optional vector field: `dst` keeps its default when the key is absent.
  void vec3_field(const json& j, const std::string& ptr, std::string_view key, glm::vec3& dst,
                  bool required = false, bool nonzero = false, bool positive = false) {
    const json* f = field(j, key);
    const std::string p = ptr + "/" + std::string(key);
    if (f == nullptr) {
      if (required) error(p, "is required");
      return;
    }
    const auto v = vec3(*f, p);
    if (!v) return;
    if (nonzero && !checks::nonzero(*v)) return error(p, "must not be a zero-length vector");
    if (positive && !(v->x > 0.0f && v->y > 0.0f && v->z > 0.0f)) {
      // Name the component, as for every other bad number.
      for (int i = 0; i < 3; ++i) {
        if (!((*v)[i] > 0.0f)) error(p + "/" + std::to_string(i), "must be greater than 0");
      }
      return;
    }
    dst = *v;
  }

  std::optional<std::int64_t> integer(const json& j, const std::string& ptr, std::int64_t lo,
                                      std::int64_t hi) {
    const auto v = num(j, ptr);
    if (!v) return std::nullopt;
    if (std::string e = checks::integer_in(*v, lo, hi); !e.empty()) {
      error(ptr, e, e.find("limit") != std::string::npos);
      return std::nullopt;
    }
    return static_cast<std::int64_t>(*v);
  }

  void scene(const json& j) {
    if (!object(j, "", {"$schema", "width", "height", "background", "integrator", "ray_depth", "samples",
                        "ambient", "camera", "lights", "objects"})) {
      return;
    }
    const json* w = field(j, "width");
    const json* h = field(j, "height");
    if (w == nullptr) error("/width", "is required");
    if (h == nullptr) error("/height", "is required");
    if (w != nullptr && h != nullptr) {
      const auto wv = integer(*w, "/width", 1, opt_.limits.max_width);
      const auto hv = integer(*h, "/height", 1, opt_.limits.max_height);
      if (wv && hv) {
        if (*wv * *hv > opt_.limits.max_pixels) {
          error("/width", std::to_string(*wv) + "x" + std::to_string(*hv) + " exceeds the limit of " +
                              std::to_string(opt_.limits.max_pixels) + " pixels",
                true);
        } else {
          scene_.width = static_cast<int>(*wv);
          scene_.height = static_cast<int>(*hv);
        }
      }
    }
    vec3_field(j, "", "background", scene_.background);
    if (const json* f = field(j, "integrator")) {
      const auto i = f->is_string() ? integrator_from_name(f->get_ref<const std::string&>()) : std::nullopt;
      if (i) scene_.integrator = *i;
      else error("/integrator", "must be \"whitted\", \"flat\" or \"path\"");
    }
    if (const json* f = field(j, "ray_depth")) {
      if (const auto d = integer(*f, "/ray_depth", 1, opt_.limits.max_ray_depth)) {
        scene_.ray_depth = static_cast<int>(*d);
      }
    }
    if (const json* f = field(j, "samples")) {
      if (const auto n = integer(*f, "/samples", 1, opt_.limits.max_samples)) scene_.samples = static_cast<int>(*n);
    }
    vec3_field(j, "", "ambient", scene_.ambient);
    if (const json* c = field(j, "camera")) camera(*c);
    else error("/camera", "is required");
    if (const json* l = field(j, "lights")) lights(*l);
    if (const json* o = field(j, "objects")) objects(*o);
  }

  void camera(const json& j) {
    const std::string p = "/camera";
    if (!object(j, p, {"position", "right", "up", "forward", "fov_x"})) return;
    Camera& c = scene_.camera;
    vec3_field(j, p, "position", c.position, true);
    vec3_field(j, p, "right", c.right, true, true);
    vec3_field(j, p, "up", c.up, true, true);
    vec3_field(j, p, "forward", c.forward, true, true);
    const json* f = field(j, "fov_x");
    if (f == nullptr) return error(p + "/fov_x", "is required");
    if (const auto v = num(*f, p + "/fov_x")) {
      if (std::string e = checks::fov(*v); !e.empty()) return error(p + "/fov_x", e);
      c.fov_x = static_cast<float>(*v);
    }
  }

  void lights(const json& j) {
    if (!j.is_array()) return error("/lights", "must be an array");
    if (static_cast<std::int64_t>(j.size()) > opt_.limits.max_lights) {
      return error("/lights", std::to_string(j.size()) + " lights exceed the limit of " +
                                  std::to_string(opt_.limits.max_lights),
                   true);
    }
    scene_.lights.reserve(j.size());
    for (std::size_t i = 0; i < j.size(); ++i) {
      const std::string p = "/lights/" + std::to_string(i);
      const json& l = j[i];
      Light li;
      const json* type = l.is_object() ? field(l, "type") : nullptr;
      if (type != nullptr && *type == "directional") {
        if (!object(l, p, {"type", "direction", "intensity"})) continue;
        li.type = LightType::directional;
        vec3_field(l, p, "direction", li.direction, true, true);
      } else if (type != nullptr && *type == "point") {
        if (!object(l, p, {"type", "position", "intensity", "attenuation"})) continue;
        li.type = LightType::point;
        vec3_field(l, p, "position", li.position, true);
        vec3_field(l, p, "attenuation", li.attenuation);
        const glm::vec3& a = li.attenuation;
        if (a.x < 0.0f || a.y < 0.0f || a.z < 0.0f || !checks::nonzero(a)) {
          error(p + "/attenuation", "must be non-negative and not all zero");
        }
      } else if (!l.is_object()) {
        error(p, std::string("must be an object, not ") + l.type_name());
        continue;
      } else {
        error(p + "/type", "must be \"directional\" or \"point\"");
        continue;
      }
      vec3_field(l, p, "intensity", li.intensity, true);
      scene_.lights.push_back(li);
    }
  }

  void objects(const json& j) {
    if (!j.is_array()) return error("/objects", "must be an array");
    if (static_cast<std::int64_t>(j.size()) > opt_.limits.max_objects) {
      return error("/objects", std::to_string(j.size()) + " objects exceed the limit of " +
                                   std::to_string(opt_.limits.max_objects),
                   true);
    }
    scene_.objects.reserve(j.size());
    for (std::size_t i = 0; i < j.size(); ++i) {
      const std::string p = "/objects/" + std::to_string(i);
      const json& o = j[i];
      Object ob;
      if (!o.is_object()) {
        error(p, std::string("must be an object, not ") + o.type_name());
        continue;
      }
      const json* type = field(o, "type");
      std::string_view size_key;
      if (type != nullptr && *type == "plane") {
        ob.shape = ShapeType::plane;
        size_key = "normal";
      } else if (type != nullptr && *type == "ellipsoid") {
        ob.shape = ShapeType::ellipsoid;
        size_key = "radii";
      } else if (type != nullptr && *type == "box") {
        ob.shape = ShapeType::box;
        size_key = "half_size";
      } else {
        error(p + "/type", "must be \"plane\", \"ellipsoid\" or \"box\"");
        continue;
      }
      if (!object(o, p, {"type", size_key, "position", "rotation", "color", "emission", "material", "ior"})) continue;
      const bool plane = ob.shape == ShapeType::plane;
      vec3_field(o, p, size_key, ob.size, true, plane, !plane);
      vec3_field(o, p, "position", ob.position);
      vec3_field(o, p, "color", ob.color);
      vec3_field(o, p, "emission", ob.emission);
      if (const json* r = field(o, "rotation")) {
        const std::string rp = p + "/rotation";
        if (!r->is_array() || r->size() != 4) {
          error(rp, "must be an array of 4 numbers (x, y, z, w)");
        } else {
          float q[4] = {};
          bool ok = true;
          for (int k = 0; k < 4; ++k) {
            const auto x = num((*r)[k], rp + "/" + std::to_string(k));
            if (x) q[k] = static_cast<float>(*x);
            else ok = false;
          }
          if (ok && q[0] == 0.0f && q[1] == 0.0f && q[2] == 0.0f && q[3] == 0.0f) {
            error(rp, "must not be a zero quaternion");
          } else if (ok) {
            ob.rotation = glm::quat(q[3], q[0], q[1], q[2]);
          }
        }
      }
      if (const json* m = field(o, "material")) {
        if (*m == "diffuse") ob.material = Material::diffuse;
        else if (*m == "metallic") ob.material = Material::metallic;
        else if (*m == "dielectric") ob.material = Material::dielectric;
        else error(p + "/material", "must be \"diffuse\", \"metallic\" or \"dielectric\"");
      }
      if (const json* f = field(o, "ior")) {
        if (const auto v = num(*f, p + "/ior")) {
          if (std::string e = checks::positive(*v); !e.empty()) error(p + "/ior", e);
          else ob.ior = static_cast<float>(*v);
        }
      }
      scene_.objects.push_back(ob);
    }
  }

  const DecodeOptions& opt_;
  Scene scene_;
  SceneDecode out_;
};

// A float as the JSON number with the shortest decimal that reads back as it.
json jnum(float v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  double d = 0.0;
  std::from_chars(buf, res.ptr, d);
  return d;
}

json jvec(const glm::vec3& v) { return json::array({jnum(v.x), jnum(v.y), jnum(v.z)}); }

}  // namespace

SceneDecode decode_json_scene(std::string_view text, const DecodeOptions& options) {
  return JsonDecoder(options).run(text);
}

json encode_json_scene(const Scene& s) {
  json j;
  j["width"] = s.width;
  j["height"] = s.height;
  j["background"] = jvec(s.background);
  j["integrator"] = std::string(integrator_name(s.integrator));
  j["ray_depth"] = s.ray_depth;
  // Defaults of the keys that came later are left out, so scenes without
  // them keep their canonical bytes (and job keys).
  if (s.samples != 1) j["samples"] = s.samples;
  j["ambient"] = jvec(s.ambient);
  j["camera"] = {{"position", jvec(s.camera.position)}, {"right", jvec(s.camera.right)},
                 {"up", jvec(s.camera.up)},             {"forward", jvec(s.camera.forward)},
                 {"fov_x", jnum(s.camera.fov_x)}};
  json lights = json::array();
  for (const Light& l : s.lights) {
    if (l.type == LightType::directional) {
      lights.push_back({{"type", "directional"}, {"direction", jvec(l.direction)}, {"intensity", jvec(l.intensity)}});
    } else {
      lights.push_back({{"type", "point"}, {"position", jvec(l.position)}, {"intensity", jvec(l.intensity)},
                        {"attenuation", jvec(l.attenuation)}});
    }
  }
  j["lights"] = std::move(lights);
  json objects = json::array();
  for (const Object& o : s.objects) {
    json jo;
    switch (o.shape) {
      case ShapeType::plane: jo = {{"type", "plane"}, {"normal", jvec(o.size)}}; break;
      case ShapeType::ellipsoid: jo = {{"type", "ellipsoid"}, {"radii", jvec(o.size)}}; break;
      case ShapeType::box: jo = {{"type", "box"}, {"half_size", jvec(o.size)}}; break;
    }
    jo["position"] = jvec(o.position);
    jo["rotation"] = json::array({jnum(o.rotation.x), jnum(o.rotation.y), jnum(o.rotation.z), jnum(o.rotation.w)});
    jo["color"] = jvec(o.color);
    if (o.emission != glm::vec3(0.0f)) jo["emission"] = jvec(o.emission);
    jo["material"] = o.material == Material::diffuse    ? "diffuse"
                     : o.material == Material::metallic ? "metallic"
                                                        : "dielectric";
    jo["ior"] = jnum(o.ior);
    objects.push_back(std::move(jo));
  }
  j["objects"] = std::move(objects);
  return j;
}

}  // namespace rt::api
