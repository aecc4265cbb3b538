#include "api/codecs/gltf/gltf_schema.h"

#include <cmath>
#include <string>
#include <string_view>
#include <utility>

#include <nlohmann/json.hpp>

namespace rt::api {
namespace {

using nlohmann::json;

enum class Kind { index, number, string, object, indices, numbers3, numbers4, numbers16, numbers34 };

struct Prop {
  std::string_view name;
  Kind kind;
  bool required = false;
};

// glTF's integer properties (indices, counts, offsets): whole numbers >= 0.
bool is_index(const json& v) {
  if (v.is_number_unsigned()) return true;
  if (v.is_number_integer()) return v.get<std::int64_t>() >= 0;
  if (v.is_number_float()) {
    const double d = v.get<double>();
    return d >= 0 && d == std::floor(d) && d < 9.007199254740992e15;
  }
  return false;
}

bool numbers(const json& v, std::size_t n) {
  if (!v.is_array() || (n != 0 && v.size() != n)) return false;
  for (const json& e : v)
    if (!e.is_number()) return false;
  return true;
}

const char* describe_kind(Kind k) {
  switch (k) {
    case Kind::index: return "a whole number >= 0";
    case Kind::number: return "a number";
    case Kind::string: return "a string";
    case Kind::object: return "an object";
    case Kind::indices: return "an array of whole numbers >= 0";
    case Kind::numbers3: return "an array of 3 numbers";
    case Kind::numbers4: return "an array of 4 numbers";
    case Kind::numbers16: return "an array of 16 numbers";
    case Kind::numbers34: return "an array of numbers";
  }
  return "";
}

bool matches(const json& v, Kind k) {
  switch (k) {
    case Kind::index: return is_index(v);
    case Kind::number: return v.is_number();
    case Kind::string: return v.is_string();
    case Kind::object: return v.is_object();
    case Kind::indices: {
      if (!v.is_array()) return false;
      for (const json& e : v)
        if (!is_index(e)) return false;
      return true;
    }
    case Kind::numbers3: return numbers(v, 3);
    case Kind::numbers4: return numbers(v, 4);
    case Kind::numbers16: return numbers(v, 16);
    case Kind::numbers34: return numbers(v, 0);
  }
  return false;
}

class Checker {
 public:
  explicit Checker(std::vector<SceneIssue>& errors) : errors_(errors) {}

  void fail(std::string at, std::string message) {
    SceneIssue i;
    i.pointer = std::move(at);
    i.message = std::move(message);
    errors_.push_back(std::move(i));
  }

  // An object's listed properties, its name, and its extensions (an object of objects).
  bool object(const json& o, const std::string& at, std::initializer_list<Prop> props) {
    if (!o.is_object()) {
      fail(at, "must be an object");
      return false;
    }
    for (const Prop& p : props) {
      const auto it = o.find(p.name);
      if (it == o.end()) {
        if (p.required) fail(at, "needs \"" + std::string(p.name) + "\"");
        continue;
      }
      if (!matches(*it, p.kind)) fail(at + "/" + std::string(p.name), std::string("must be ") + describe_kind(p.kind));
    }
    if (const auto it = o.find("name"); it != o.end() && !it->is_string()) fail(at + "/name", "must be a string");
    if (const auto it = o.find("extensions"); it != o.end()) {
      if (!it->is_object()) {
        fail(at + "/extensions", "must be an object");
      } else {
        for (const auto& [key, value] : it->items()) {
          if (!value.is_object()) fail(at + "/extensions/" + key.substr(0, 60), "must be an object");
        }
      }
    }
    return true;
  }

  // A top-level array of objects, each checked by `each`.
  template <typename Each>
  void array(const json& doc, std::string_view name, Each each) {
    const auto it = doc.find(name);
    if (it == doc.end()) return;
    std::string at = "/";  // (not "/" + std::string(name): GCC 12's -Wrestrict false positive)
    at += name;
    if (!it->is_array()) {
      fail(at, "must be an array");
      return;
    }
    for (std::size_t i = 0; i < it->size(); ++i) each((*it)[i], at + "/" + std::to_string(i));
  }

  void texture_info(const json& o, const std::string& at, std::string_view name) {
    const auto it = o.find(name);
    if (it == o.end()) return;
    object(*it, at + "/" + std::string(name), {{"index", Kind::index, true}, {"texCoord", Kind::index},
                                                {"scale", Kind::number}, {"strength", Kind::number}});
  }

 private:
  std::vector<SceneIssue>& errors_;
};

}  // namespace

void check_gltf_types(const json& doc, std::vector<SceneIssue>& errors) {
  Checker c(errors);
  if (!c.object(doc, "", {{"asset", Kind::object, true}, {"scene", Kind::index}})) return;
  c.array(doc, "scenes", [&](const json& o, const std::string& at) { c.object(o, at, {{"nodes", Kind::indices}}); });
  c.array(doc, "nodes", [&](const json& o, const std::string& at) {
    c.object(o, at, {{"children", Kind::indices}, {"mesh", Kind::index}, {"camera", Kind::index}, {"skin", Kind::index},
                     {"matrix", Kind::numbers16}, {"translation", Kind::numbers3}, {"scale", Kind::numbers3},
                     {"rotation", Kind::numbers4}});
  });
  c.array(doc, "meshes", [&](const json& o, const std::string& at) {
    if (!c.object(o, at, {})) return;
    const auto p = o.find("primitives");
    if (p == o.end() || !p->is_array()) {
      c.fail(at + "/primitives", "must be an array of primitives");
      return;
    }
    for (std::size_t i = 0; i < p->size(); ++i) {
      const std::string pat = at + "/primitives/" + std::to_string(i);
      if (!c.object((*p)[i], pat, {{"attributes", Kind::object, true}, {"indices", Kind::index},
                                   {"material", Kind::index}, {"mode", Kind::index}})) {
        continue;
      }
      if (const auto a = (*p)[i].find("attributes"); a != (*p)[i].end() && a->is_object()) {
        for (const auto& [key, value] : a->items()) {
          if (!is_index(value)) c.fail(pat + "/attributes/" + key.substr(0, 60), "must be an accessor index");
        }
      }
    }
  });
  c.array(doc, "accessors", [&](const json& o, const std::string& at) {
    c.object(o, at, {{"bufferView", Kind::index}, {"byteOffset", Kind::index}, {"componentType", Kind::index, true},
                     {"count", Kind::index, true}, {"type", Kind::string, true}, {"sparse", Kind::object}});
  });
  c.array(doc, "bufferViews", [&](const json& o, const std::string& at) {
    c.object(o, at, {{"buffer", Kind::index, true}, {"byteOffset", Kind::index}, {"byteLength", Kind::index, true},
                     {"byteStride", Kind::index}});
  });
  c.array(doc, "buffers", [&](const json& o, const std::string& at) {
    c.object(o, at, {{"byteLength", Kind::index, true}, {"uri", Kind::string}});
  });
  c.array(doc, "materials", [&](const json& o, const std::string& at) {
    if (!c.object(o, at, {{"pbrMetallicRoughness", Kind::object}, {"emissiveFactor", Kind::numbers3}})) return;
    for (const char* t : {"normalTexture", "occlusionTexture", "emissiveTexture"}) c.texture_info(o, at, t);
    if (const auto p = o.find("pbrMetallicRoughness"); p != o.end() && p->is_object()) {
      const std::string pat = at + "/pbrMetallicRoughness";
      c.object(*p, pat, {{"baseColorFactor", Kind::numbers4}, {"metallicFactor", Kind::number},
                         {"roughnessFactor", Kind::number}});
      for (const char* t : {"baseColorTexture", "metallicRoughnessTexture"}) c.texture_info(*p, pat, t);
    }
  });
  c.array(doc, "cameras", [&](const json& o, const std::string& at) {
    if (!c.object(o, at, {{"type", Kind::string, true}, {"perspective", Kind::object}})) return;
    if (const auto p = o.find("perspective"); p != o.end() && p->is_object()) {
      c.object(*p, at + "/perspective", {{"yfov", Kind::number, true}, {"aspectRatio", Kind::number},
                                         {"znear", Kind::number}, {"zfar", Kind::number}});
    }
  });
  c.array(doc, "textures", [&](const json& o, const std::string& at) {
    c.object(o, at, {{"sampler", Kind::index}, {"source", Kind::index}});
  });
  for (const char* name : {"images", "samplers", "skins", "animations"}) {
    c.array(doc, name, [&](const json& o, const std::string& at) { c.object(o, at, {}); });
  }
  if (const auto e = doc.find("extensions"); e != doc.end() && e->is_object()) {
    if (const auto l = e->find("KHR_lights_punctual"); l != e->end() && l->is_object()) {
      if (const auto lights = l->find("lights"); lights != l->end()) {
        const std::string at = "/extensions/KHR_lights_punctual/lights";
        if (!lights->is_array()) {
          c.fail(at, "must be an array");
        } else {
          for (std::size_t i = 0; i < lights->size(); ++i) {
            c.object((*lights)[i], at + "/" + std::to_string(i),
                     {{"type", Kind::string, true}, {"color", Kind::numbers3}, {"intensity", Kind::number},
                      {"range", Kind::number}, {"spot", Kind::object}});
          }
        }
      }
    }
  }
}

}  // namespace rt::api
