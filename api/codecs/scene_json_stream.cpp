#include "api/codecs/scene_json_stream.h"

#include <algorithm>
#include <cmath>
#include <utility>

#include "api/codecs/scene_checks.h"

namespace rt::api {

using nlohmann::json;

std::string escape_pointer_token(std::string_view k) {
  std::string out;
  out.reserve(k.size());
  for (char c : k) {
    if (c == '~') out += "~0";
    else if (c == '/') out += "~1";
    else out += c;
  }
  return out;
}

namespace {

// Values (scalars and containers) one element may hold outside its mesh
// arrays: a triangle object with every key has 33, a mesh object 30.
constexpr std::int64_t kElementValues = 256;
// Values of the top level outside the streamed arrays, beyond the lights'
// share (a point light is 14): the camera, the scalars, a "$schema" string.
constexpr std::int64_t kRootValues = 256;
constexpr std::size_t kArrayErrors = 8;  // bad elements named an array; the rest only counted

enum class Capture : std::uint8_t { none, positions, normals, indices };

std::int64_t saturating_mul(std::int64_t a, std::int64_t k) {  // a >= 0, k > 0
  constexpr std::int64_t kCap = std::int64_t{1} << 58;
  return a > kCap / k ? kCap : a * k;
}

std::string short_what(const char* what) {
  std::string s(what);
  // "[json.exception.parse_error.101] parse error at line 1, column 2: syntax error ..." -> the reason;
  // "[json.exception.out_of_range.406] number overflow parsing '1e400'" -> after the tag.
  if (const auto p = s.find(": "); p != std::string::npos) return s.substr(p + 2);
  if (const auto p = s.find("] "); p != std::string::npos) return s.substr(p + 2);
  return s;
}

class StreamHandler final : public nlohmann::json_sax<json> {
 public:
  StreamHandler(const SceneLimits& limits, SceneJsonSink& sink, SceneJsonStream& out)
      : sink_(sink),
        out_(out),
        max_objects_elements_(limits.max_objects + limits.max_triangles),
        max_meshes_elements_(limits.max_objects),
        max_indices_(saturating_mul(limits.max_triangles, 3)),
        max_coordinates_(saturating_mul(limits.max_triangles, 9)),
        max_root_values_(saturating_mul(limits.max_lights, 16) + kRootValues),
        max_triangles_(limits.max_triangles) {}

  bool null() override { return scalar(json(nullptr), "null"); }
  bool boolean(bool v) override { return scalar(json(v), "a boolean"); }
  bool string(string_t& v) override { return scalar(json(std::move(v)), "a string"); }
  bool binary(binary_t& v) override { return scalar(json::binary(std::move(v)), "binary"); }

  bool number_integer(number_integer_t v) override {
    if (skip_ > 0) return true;
    if (capturing()) {
      if (top().capture == Capture::indices) return bad_element("must be at least 0");
      return coordinate(static_cast<double>(v));
    }
    return scalar(json(v), "");
  }
  bool number_unsigned(number_unsigned_t v) override {
    if (skip_ > 0) return true;
    if (capturing()) {
      if (top().capture == Capture::indices) {
        if (v > 0xffffffffULL) return bad_element("exceeds the largest index, 4294967295");
        return index(static_cast<std::uint32_t>(v));
      }
      return coordinate(static_cast<double>(v));
    }
    return scalar(json(v), "");
  }
  bool number_float(number_float_t v, const string_t&) override {
    if (skip_ > 0) return true;
    if (capturing()) {
      if (top().capture == Capture::indices) {
        if (v != std::floor(v)) return bad_element("must be a whole number");
        if (v < 0) return bad_element("must be at least 0");
        if (v > 4294967295.0) return bad_element("exceeds the largest index, 4294967295");
        return index(static_cast<std::uint32_t>(v));
      }
      return coordinate(v);
    }
    return scalar(json(v), "");
  }

  bool start_object(std::size_t) override { return open(false); }
  bool start_array(std::size_t) override { return open(true); }
  bool end_object() override { return close(); }
  bool end_array() override { return close(); }

  bool key(string_t& k) override {
    if (skip_ > 0) return true;
    Level& l = top();
    l.key = std::move(k);
    if (stack_.size() == 1) {
      for (const auto section : {StreamSection::objects, StreamSection::meshes}) {
        if (l.key != section_key(section)) continue;
        auto& seen = seen_[static_cast<int>(section)];
        if (seen) sink_.restart(section);
        seen = true;
      }
    }
    return true;
  }

  bool parse_error(std::size_t, const std::string&, const nlohmann::detail::exception& e) override {
    if (const auto* pe = dynamic_cast<const json::parse_error*>(&e)) {
      fail("", "invalid JSON at byte " + std::to_string(pe->byte) + ": " + short_what(e.what()));
    } else {
      // Valid syntax the parser still refuses: a number beyond double range (1e400).
      fail(pointer(), short_what(e.what()));
    }
    return false;
  }

 private:
  struct Level {
    bool array = false;
    json* ref = nullptr;      // the container being built; nullptr for a captured array
    std::size_t index = 0;    // array: elements completed so far = index of the current one
    std::string key;          // object: the current key
    Capture capture = Capture::none;
    bool element = false;     // the element of a streamed array
    int section = -1;         // a streamed array: its StreamSection
  };

  static std::string_view section_key(StreamSection s) { return s == StreamSection::objects ? "objects" : "meshes"; }

  Level& top() { return stack_.back(); }
  [[nodiscard]] bool capturing() const { return !stack_.empty() && stack_.back().capture != Capture::none; }
  [[nodiscard]] bool in_element() const { return element_depth_ > 0; }

  // The pointer of the value being read.
  std::string pointer() const {
    std::string p;
    for (std::size_t i = 0; i < stack_.size(); ++i) {
      p += '/';
      p += stack_[i].array ? std::to_string(stack_[i].index) : escape_pointer_token(stack_[i].key);
    }
    return p;
  }

  bool fail(std::string ptr, std::string msg, bool limit = false) {
    if (!out_.error) out_.error = SceneIssue{0, std::move(ptr), std::move(msg)};
    out_.over_limit = out_.over_limit || limit;
    return false;
  }

  // Counts one value against the bound of where it is.
  bool count_value() {
    if (in_element()) {
      if (++element_values_ <= kElementValues) return true;
      std::string p;
      for (std::size_t i = 0; i < 2; ++i) {
        p += '/';
        p += stack_[i].array ? std::to_string(stack_[i].index) : escape_pointer_token(stack_[i].key);
      }
      return fail(p, "more than " + std::to_string(kElementValues) + " values, more than any scene object has", true);
    }
    if (++root_values_ <= max_root_values_) return true;
    return fail("", "more than " + std::to_string(max_root_values_) + " values outside \"objects\" and \"meshes\", "
                    "more than any scene within the limits has",
                true);
  }

  // Where a new value goes: the element being built, the top-level document,
  // or (for an element of a streamed array) a fresh element.
  json* insert(json&& v) {
    if (stack_.empty()) {
      out_.root = std::move(v);
      return &out_.root;
    }
    Level& t = top();
    if (t.array) {
      auto& a = t.ref->get_ref<json::array_t&>();
      a.push_back(std::move(v));
      return &a.back();
    }
    json& slot = (*t.ref)[t.key];
    slot = std::move(v);
    return &slot;
  }

  // An element of a streamed array opens or is a scalar: the limits on their count.
  bool count_element() {
    Level& t = top();
    const auto section = static_cast<StreamSection>(t.section);
    const std::int64_t bound = section == StreamSection::objects ? max_objects_elements_ : max_meshes_elements_;
    if (static_cast<std::int64_t>(t.index) < bound) return true;
    std::string p(1, '/');
    p += section_key(section);
    return fail(std::move(p),
                section == StreamSection::objects
                    ? "more than " + std::to_string(bound) + " objects and triangles (the limits)"
                    : "more than " + std::to_string(bound) + " meshes (the limit of objects)",
                true);
  }

  bool hand_over(json& value) {
    Level& t = top();
    const auto section = static_cast<StreamSection>(t.section);
    const std::size_t i = t.index++;
    const bool go_on = sink_.element(section, i, value, arrays_);
    arrays_ = MeshArrays{};
    element_values_ = 0;
    if (!go_on) out_.stopped = true;
    return go_on;
  }

  bool scalar(json&& v, const char* what) {
    if (skip_ > 0) return true;
    if (capturing()) return bad_element(std::string("must be a number, not ") + what);
    if (!stack_.empty() && top().section >= 0) {  // a scalar element of "objects" / "meshes"
      if (!count_element()) return false;
      return hand_over(v);
    }
    if (!count_value()) return false;
    insert(std::move(v));
    if (!stack_.empty() && top().array) ++top().index;
    return true;
  }

  bool open(bool array) {
    if (skip_ > 0) {
      ++skip_;
      return true;
    }
    if (capturing()) {
      if (!bad_element(array ? "must be a number, not an array" : "must be a number, not an object")) return false;
      skip_ = 1;  // its contents are not read (the index was counted by bad_element)
      return true;
    }
    Level l;
    l.array = array;
    if (!stack_.empty() && top().section >= 0) {  // an element of "objects" / "meshes"
      if (!count_element()) return false;
      element_ = array ? json::array() : json::object();
      l.ref = &element_;
      l.element = true;
      element_depth_ = 1;
      element_values_ = 0;
      stack_.push_back(std::move(l));
      return true;
    }
    if (array && stack_.size() == 1 && !top().array && (top().key == "objects" || top().key == "meshes")) {
      if (!count_value()) return false;
      l.ref = insert(json::array());  // stays empty: its elements go to the sink
      l.section = static_cast<int>(top().key == "objects" ? StreamSection::objects : StreamSection::meshes);
      stack_.push_back(std::move(l));
      return true;
    }
    if (array && !stack_.empty() && top().element && !top().array) {
      const std::string& k = top().key;
      const Capture c = k == "positions" ? Capture::positions
                        : k == "normals" ? Capture::normals
                        : k == "indices" ? Capture::indices
                                         : Capture::none;
      if (c != Capture::none) {
        if (!count_value()) return false;
        insert(json::binary({}));  // the marker: this key's numbers are in the MeshArrays
        start_capture(c);
        l.capture = c;
        stack_.push_back(std::move(l));
        return true;
      }
    }
    if (!count_value()) return false;
    l.ref = insert(array ? json::array() : json::object());
    if (element_depth_ > 0) ++element_depth_;
    stack_.push_back(std::move(l));
    return true;
  }

  bool close() {
    if (skip_ > 0) {
      --skip_;  // its index was counted when it opened
      return true;
    }
    Level l = std::move(stack_.back());
    stack_.pop_back();
    if (l.capture != Capture::none) {
      ++top().index;  // no-op for an object parent; harmless
      return true;
    }
    if (l.element) {
      element_depth_ = 0;
      return hand_over(element_);
    }
    if (element_depth_ > 0) --element_depth_;
    if (!stack_.empty() && top().array) ++top().index;
    return true;
  }

  // ------------------------------------------------------------ captured arrays
  std::vector<float>& floats() {
    return top().capture == Capture::normals ? arrays_.normals : arrays_.positions;
  }

  void start_capture(Capture c) {
    const std::string prefix = pointer();  // the array's own pointer (its key is the top level's)
    // A repeated key: the later array wins, with its own errors.
    std::erase_if(arrays_.errors, [&](const SceneIssue& e) { return e.pointer.rfind(prefix + "/", 0) == 0; });
    if (c == Capture::indices) {
      arrays_.has_indices = true;
      arrays_.indices.clear();
    } else if (c == Capture::normals) {
      arrays_.has_normals = true;
      arrays_.normals.clear();
    } else {
      arrays_.has_positions = true;
      arrays_.positions.clear();
    }
  }

  bool bad_element(const std::string& why) {
    if (arrays_.errors.size() < kArrayErrors) arrays_.errors.push_back({0, pointer(), why});
    ++top().index;
    return true;
  }

  bool coordinate(double v) {
    if (!(std::fabs(v) <= checks::kFloatMax)) return bad_element(checks::finite_float(v));
    const bool normals = top().capture == Capture::normals;
    std::int64_t& total = normals ? normals_ : positions_;
    if (++total > max_coordinates_) {
      return fail(pointer(), "more than " + std::to_string(max_coordinates_) + " " + (normals ? "normal" : "position") +
                                 " coordinates in all (9 a triangle of the limit of " +
                                 std::to_string(max_triangles_) + " triangles)",
                  true);
    }
    floats().push_back(static_cast<float>(v));
    ++top().index;
    return true;
  }

  bool index(std::uint32_t v) {
    if (++indices_ > max_indices_) {
      return fail(pointer(), "more than " + std::to_string(max_indices_) + " indices in all (3 a triangle of the limit of " +
                                 std::to_string(max_triangles_) + " triangles)",
                  true);
    }
    arrays_.indices.push_back(v);
    ++top().index;
    return true;
  }

  SceneJsonSink& sink_;
  SceneJsonStream& out_;
  std::int64_t max_objects_elements_, max_meshes_elements_, max_indices_, max_coordinates_, max_root_values_,
      max_triangles_;
  std::vector<Level> stack_;
  json element_;            // the element being built
  MeshArrays arrays_;       // its mesh arrays
  int element_depth_ = 0;   // open containers of the element (0: not in one)
  int skip_ = 0;            // open containers inside a captured array, not read
  std::int64_t element_values_ = 0, root_values_ = 0;
  std::int64_t positions_ = 0, normals_ = 0, indices_ = 0;  // captured numbers in all
  bool seen_[2] = {false, false};
};

}  // namespace

SceneJsonStream stream_scene_json(std::string_view text, const SceneLimits& limits, SceneJsonSink& sink) {
  SceneJsonStream out;
  StreamHandler handler(limits, sink, out);
  json::sax_parse(text.begin(), text.end(), &handler);
  return out;
}

}  // namespace rt::api
