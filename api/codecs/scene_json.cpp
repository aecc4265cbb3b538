#include "api/codecs/scene_json.h"

#include <algorithm>
#include <charconv>
#include <cstdint>
#include <cmath>
#include <initializer_list>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include <glm/matrix.hpp>
#include <nlohmann/json.hpp>

#include "api/codecs/scene_checks.h"
#include "api/codecs/scene_json_stream.h"
#include "core/integrators/integrator_name.h"

namespace rt::api {

using nlohmann::json;

namespace {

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

constexpr std::size_t kMaxErrors = 100;  // then the pass stops: a scene with this many is not one mistake

class JsonDecoder final : public SceneJsonSink {
 public:
  explicit JsonDecoder(const DecodeOptions& o) : opt_(o) {}

  SceneDecode run(std::string_view text) {
    if (nesting_depth(text, kMaxJsonDepth) > kMaxJsonDepth) {
      error("", "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
      return std::move(out_);
    }
    // The elements of "objects" and "meshes" are decoded as they stream by
    // (element() below); their errors are listed after the top level's.
    target_ = &objects_errors_;
    SceneJsonStream doc = stream_scene_json(text, opt_.limits, *this);
    target_ = &out_.errors;
    if (doc.error) {
      out_.errors.push_back(std::move(*doc.error));
      out_.over_limit = out_.over_limit || doc.over_limit;
      return std::move(out_);
    }
    if (doc.stopped) {  // an element over a limit, or too many errors: those errors say it
      append(objects_errors_);
      append(meshes_errors_);
      return std::move(out_);
    }
    scene(doc.root);
    append(objects_errors_);
    append(meshes_errors_);
    link_meshes();
    if (out_.errors.empty()) out_.scene = std::move(scene_);
    return std::move(out_);
  }

 private:
  void append(std::vector<SceneIssue>& from) {
    for (auto& e : from) out_.errors.push_back(std::move(e));
    from.clear();
  }

  void error(std::string pointer, std::string msg, bool limit = false) {
    if (limit) out_.over_limit = true;
    target_->push_back({0, std::move(pointer), std::move(msg)});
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
      if (!known) error(ptr + "/" + escape_pointer_token(k), "unknown key '" + k.substr(0, 64) + "'");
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
                        "ambient", "camera", "lights", "objects", "meshes"})) {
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
    // Their elements were decoded as they streamed by: only the type is left to check.
    if (const json* o = field(j, "objects"); o != nullptr && !o->is_array()) error("/objects", "must be an array");
    if (const json* m = field(j, "meshes"); m != nullptr && !m->is_array()) error("/meshes", "must be an array");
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

  // ------------------------------------------------ streamed elements (sink)
  bool element(StreamSection section, std::size_t index, json& value, MeshArrays& arrays) override {
    if (section == StreamSection::objects) {
      target_ = &objects_errors_;
      scene_object(index, value, arrays);
    } else {
      target_ = &meshes_errors_;
      shared_mesh(index, value, arrays);
    }
    target_ = &objects_errors_;
    if (out_.over_limit) return false;  // nothing more is allocated past a limit
    return objects_errors_.size() + meshes_errors_.size() < kMaxErrors;
  }

  void restart(StreamSection section) override {
    if (section == StreamSection::objects) {
      scene_.objects.clear();
      inline_meshes_.clear();
      mesh_refs_.clear();
      objects_errors_.clear();
      objects_ = triangles_ = 0;
    } else {
      shared_meshes_.clear();
      meshes_errors_.clear();
    }
  }

  // The position, rotation, color, emission, material and ior of any object.
  void placement_and_material(const json& o, const std::string& p, Object& ob) {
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
  }

  // Counts an object against its limit (SceneLimits: triangle objects and
  // mesh triangles against max_triangles, the others against max_objects).
  bool count(std::int64_t objects, std::int64_t triangles) {
    objects_ += objects;
    triangles_ += triangles;
    if (objects_ > opt_.limits.max_objects) {
      error("/objects", "more than " + std::to_string(opt_.limits.max_objects) + " objects (the limit)", true);
      return false;
    }
    if (triangles_ > opt_.limits.max_triangles) {
      error("/objects", "more than " + std::to_string(opt_.limits.max_triangles) +
                            " triangles in all, mesh triangles counted once for each object placing them (the limit)",
            true);
      return false;
    }
    return true;
  }

  void scene_object(std::size_t i, json& o, MeshArrays& arrays) {
    const std::string p = "/objects/" + std::to_string(i);
    if (!o.is_object()) return error(p, std::string("must be an object, not ") + o.type_name());
    const json* type = field(o, "type");
    Object ob;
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
    } else if (type != nullptr && *type == "triangle") {
      return triangle(p, o, ob);
    } else if (type != nullptr && *type == "mesh") {
      return mesh_object(i, p, o, arrays, ob);
    } else {
      return error(p + "/type", "must be \"plane\", \"ellipsoid\", \"box\", \"triangle\" or \"mesh\"");
    }
    if (!count(1, 0)) return;
    if (!object(o, p, {"type", size_key, "position", "rotation", "color", "emission", "material", "ior"})) return;
    const bool plane = ob.shape == ShapeType::plane;
    vec3_field(o, p, size_key, ob.size, true, plane, !plane);
    placement_and_material(o, p, ob);
    scene_.objects.push_back(ob);
  }

  // {"type": "triangle", "vertices": [A, B, C]} (SCENE.md §5).
  void triangle(const std::string& p, const json& o, Object& ob) {
    ob.shape = ShapeType::triangle;
    if (!count(0, 1)) return;
    if (!object(o, p, {"type", "vertices", "position", "rotation", "color", "emission", "material", "ior"})) return;
    const std::string vp = p + "/vertices";
    const json* v = field(o, "vertices");
    if (v == nullptr) {
      error(vp, "is required");
    } else if (!v->is_array() || v->size() != 3) {
      error(vp, "must be an array of 3 vertices, each an array of 3 numbers");
    } else {
      bool ok = true;
      for (std::size_t k = 0; k < 3; ++k) {
        const auto x = vec3((*v)[k], vp + "/" + std::to_string(k));
        if (x) ob.vertices[k] = *x;
        else ok = false;
      }
      if (ok && checks::zero_area(ob.vertices[0], ob.vertices[1], ob.vertices[2])) {
        error(vp, "the triangle has zero area (its vertices are on one line): no ray can hit it");
      }
    }
    placement_and_material(o, p, ob);
    scene_.objects.push_back(ob);
  }

  // The checks of a mesh's arrays, wherever it is ("/objects/3" or "/meshes/0").
  std::shared_ptr<const Mesh> mesh_arrays(const std::string& p, const json& o, MeshArrays& a) {
    for (auto& e : a.errors) target_->push_back(std::move(e));
    bool ok = a.errors.empty();
    for (const char* key : {"positions", "indices", "normals"}) {
      const json* f = field(o, key);
      if (f == nullptr) {
        if (std::string_view(key) != "normals") {
          error(p + "/" + key, "is required");
          ok = false;
        }
      } else if (!f->is_binary()) {  // the stream captures every array of these keys
        error(p + "/" + key, std::string("must be an array of numbers, not ") + f->type_name());
        ok = false;
      }
    }
    if (!ok) return nullptr;
    const bool has_normals = field(o, "normals") != nullptr;
    if (a.positions.empty()) {
      error(p + "/positions", "must not be empty");
      ok = false;
    } else if (a.positions.size() % 3 != 0) {
      error(p + "/positions", "has " + std::to_string(a.positions.size()) +
                                  " numbers, not a multiple of 3 (x, y, z a vertex)");
      ok = false;
    }
    if (a.indices.empty()) {
      error(p + "/indices", "must not be empty: a mesh has at least one triangle");
      ok = false;
    } else if (a.indices.size() % 3 != 0) {
      error(p + "/indices", "has " + std::to_string(a.indices.size()) + " indices, not a multiple of 3 (3 a triangle)");
      ok = false;
    }
    if (has_normals && a.normals.size() != a.positions.size()) {
      error(p + "/normals", "has " + std::to_string(a.normals.size()) + " numbers, not one normal (3 numbers) for each position (" +
                                std::to_string(a.positions.size()) + ")");
      ok = false;
    }
    if (!ok) return nullptr;
    const std::size_t vertices = a.positions.size() / 3;
    std::size_t bad = 0;
    for (std::size_t k = 0; k < a.indices.size(); ++k) {
      if (a.indices[k] < vertices) continue;
      if (++bad <= 8) {
        error(p + "/indices/" + std::to_string(k), "index " + std::to_string(a.indices[k]) +
                                                      " is out of range: the mesh has " + std::to_string(vertices) +
                                                      " vertices");
      }
    }
    for (std::size_t v = 0; v < a.normals.size() / 3; ++v) {
      const float* n = &a.normals[3 * v];
      if (n[0] != 0.0f || n[1] != 0.0f || n[2] != 0.0f) continue;
      if (++bad <= 16) error(p + "/normals/" + std::to_string(3 * v), "the normal of vertex " + std::to_string(v) + " is a zero-length vector");
    }
    if (bad > 0) return nullptr;
    auto mesh = std::make_shared<Mesh>();
    mesh->positions.resize(vertices);
    for (std::size_t v = 0; v < vertices; ++v) mesh->positions[v] = {a.positions[3 * v], a.positions[3 * v + 1], a.positions[3 * v + 2]};
    if (has_normals) {
      mesh->normals.resize(vertices);
      for (std::size_t v = 0; v < vertices; ++v) mesh->normals[v] = {a.normals[3 * v], a.normals[3 * v + 1], a.normals[3 * v + 2]};
    }
    mesh->indices = std::move(a.indices);
    return mesh;
  }

  // An element of the top-level "meshes": a mesh that objects place by "mesh": k.
  void shared_mesh(std::size_t i, const json& o, MeshArrays& arrays) {
    const std::string p = "/meshes/" + std::to_string(i);
    if (!o.is_object()) return error(p, std::string("must be an object, not ") + o.type_name());
    if (!object(o, p, {"positions", "indices", "normals"})) return;
    auto m = mesh_arrays(p, o, arrays);
    shared_meshes_.push_back(m);  // a null one keeps the indices of the others (its errors fail the decode)
  }

  // {"type": "mesh", "positions": [...], "indices": [...], "normals": [...]}
  // or {"type": "mesh", "mesh": k} placing "meshes"[k]; "linear" (9 numbers,
  // row-major) is the linear part applied before rotation and position.
  void mesh_object(std::size_t i, const std::string& p, const json& o, MeshArrays& arrays, Object& ob) {
    ob.shape = ShapeType::mesh;
    if (!count(1, 0)) return;
    if (!object(o, p, {"type", "positions", "indices", "normals", "mesh", "linear", "position", "rotation", "color",
                       "emission", "material", "ior"})) {
      return;
    }
    const json* ref = field(o, "mesh");
    MeshRef r{scene_.objects.size(), ref != nullptr, 0, i};
    if (ref != nullptr) {
      for (const char* key : {"positions", "indices", "normals"}) {
        if (field(o, key) != nullptr) {
          error(p + "/" + key, "a mesh object has either \"mesh\" or its own positions and indices, not both");
        }
      }
      const auto k = integer(*ref, p + "/mesh", 0, 0xffffffffLL);
      if (k) r.k = static_cast<std::uint64_t>(*k);
    } else {
      auto m = mesh_arrays(p, o, arrays);
      if (m == nullptr) return;
      if (!count(0, static_cast<std::int64_t>(m->triangle_count()))) return;
      r.k = inline_meshes_.size();
      inline_meshes_.push_back(std::move(m));
    }
    if (const json* l = field(o, "linear")) {
      const std::string lp = p + "/linear";
      if (!l->is_array() || l->size() != 9) {
        error(lp, "must be an array of 9 numbers (a 3x3 matrix, row by row)");
      } else {
        glm::mat3 m(1.0f);
        bool ok = true;
        for (std::size_t k = 0; k < 9; ++k) {
          const auto x = num((*l)[k], lp + "/" + std::to_string(k));
          if (x) m[static_cast<int>(k % 3)][static_cast<int>(k / 3)] = static_cast<float>(*x);  // glm: m[column][row]
          else ok = false;
        }
        const float det = glm::determinant(m);
        if (ok && !(std::isfinite(det) && det != 0.0f)) {
          error(lp, "must be invertible (its determinant is 0 or overflows a float): normals transform by its inverse");
        } else if (ok) {
          ob.linear = m;
        }
      }
    }
    placement_and_material(o, p, ob);
    mesh_refs_.push_back(r);
    scene_.objects.push_back(ob);
  }

  // After the pass: Scene::meshes is "meshes" then the objects' own meshes;
  // every "mesh": k is checked and its triangles counted once per placement.
  void link_meshes() {
    if (!out_.errors.empty()) return;
    const std::size_t shared = shared_meshes_.size();
    for (const MeshRef& r : mesh_refs_) {
      Object& ob = scene_.objects[r.object];
      if (!r.shared) {
        ob.mesh = static_cast<std::uint32_t>(shared + r.k);
        continue;
      }
      const std::string p = "/objects/" + std::to_string(r.element) + "/mesh";
      if (r.k >= shared) {
        error(p, "refers to mesh " + std::to_string(r.k) + ", but \"meshes\" has " + std::to_string(shared));
        continue;
      }
      ob.mesh = static_cast<std::uint32_t>(r.k);
      triangles_ += static_cast<std::int64_t>(shared_meshes_[r.k]->triangle_count());
      if (triangles_ > opt_.limits.max_triangles) {
        return error(p, "more than " + std::to_string(opt_.limits.max_triangles) +
                            " triangles in all, mesh triangles counted once for each object placing them (the limit)",
                     true);
      }
    }
    scene_.meshes = std::move(shared_meshes_);
    for (auto& m : inline_meshes_) scene_.meshes.push_back(std::move(m));
  }

  const DecodeOptions& opt_;
  Scene scene_;
  SceneDecode out_;
  std::vector<SceneIssue>* target_ = &out_.errors;  // where error() writes
  std::vector<SceneIssue> objects_errors_, meshes_errors_;
  std::int64_t objects_ = 0;    // analytic and mesh objects (max_objects)
  std::int64_t triangles_ = 0;  // triangle objects and mesh placements so far (max_triangles)
  std::vector<std::shared_ptr<const Mesh>> shared_meshes_;  // "meshes", in order
  std::vector<std::shared_ptr<const Mesh>> inline_meshes_;  // mesh objects' own, in object order
  struct MeshRef {
    std::size_t object;    // index in scene_.objects
    bool shared;           // "mesh": k; else the object's own mesh, k its index in inline_meshes_
    std::uint64_t k;
    std::size_t element;   // the element's index in "objects", for the pointer
  };
  std::vector<MeshRef> mesh_refs_;
};

// A float as the JSON number with the shortest decimal that reads back as
// it (the double of that decimal, which nlohmann writes back the same way).
// The largest float is the exception: its shortest decimal is past it as a
// double, which the decoder refuses; its exact value is written instead.
json jnum(float v) {
  char buf[32];
  const auto res = std::to_chars(buf, buf + sizeof buf, v);
  double d = 0.0;
  std::from_chars(buf, res.ptr, d);
  if (std::fabs(d) > checks::kFloatMax) return static_cast<double>(v);
  return d;
}

json jvec(const glm::vec3& v) { return json::array({jnum(v.x), jnum(v.y), jnum(v.z)}); }

// A mesh's arrays, flat, into `j` (an object or a "meshes" element).
void put_mesh_arrays(json& j, const Mesh* m) {
  json positions = json::array(), indices = json::array(), normals = json::array();
  if (m != nullptr) {
    auto& pa = positions.get_ref<json::array_t&>();
    pa.reserve(m->positions.size() * 3);
    for (const glm::vec3& v : m->positions) {
      pa.push_back(jnum(v.x));
      pa.push_back(jnum(v.y));
      pa.push_back(jnum(v.z));
    }
    auto& ia = indices.get_ref<json::array_t&>();
    ia.reserve(m->indices.size());
    for (const std::uint32_t i : m->indices) ia.emplace_back(i);
    auto& na = normals.get_ref<json::array_t&>();
    na.reserve(m->normals.size() * 3);
    for (const glm::vec3& v : m->normals) {
      na.push_back(jnum(v.x));
      na.push_back(jnum(v.y));
      na.push_back(jnum(v.z));
    }
  }
  j["positions"] = std::move(positions);
  j["indices"] = std::move(indices);
  if (m != nullptr && !m->normals.empty()) j["normals"] = std::move(normals);
}

// Whether every mesh is placed by exactly one object, in order (the i-th
// mesh object places mesh i): then each is written inside its object, as
// every text and JSON scene without "meshes" decodes. Otherwise (a glTF
// mesh placed by several nodes) they are written once in "meshes" and
// referenced by index, so decoding the JSON gives the same Scene::meshes.
bool meshes_inline(const Scene& s) {
  std::size_t next = 0;
  for (const Object& o : s.objects) {
    if (o.shape != ShapeType::mesh) continue;
    if (o.mesh != next) return false;
    ++next;
  }
  return next == s.meshes.size();
}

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
  const bool inline_meshes = meshes_inline(s);
  if (!inline_meshes) {
    json meshes = json::array();
    for (const auto& m : s.meshes) {
      json jm = json::object();
      put_mesh_arrays(jm, m.get());
      meshes.push_back(std::move(jm));
    }
    j["meshes"] = std::move(meshes);
  }
  json objects = json::array();
  for (const Object& o : s.objects) {
    json jo;
    switch (o.shape) {
      case ShapeType::plane: jo = {{"type", "plane"}, {"normal", jvec(o.size)}}; break;
      case ShapeType::ellipsoid: jo = {{"type", "ellipsoid"}, {"radii", jvec(o.size)}}; break;
      case ShapeType::box: jo = {{"type", "box"}, {"half_size", jvec(o.size)}}; break;
      case ShapeType::triangle:
        jo = {{"type", "triangle"},
              {"vertices", json::array({jvec(o.vertices[0]), jvec(o.vertices[1]), jvec(o.vertices[2])})}};
        break;
      case ShapeType::mesh: {
        jo = {{"type", "mesh"}};
        if (inline_meshes) put_mesh_arrays(jo, o.mesh < s.meshes.size() ? s.meshes[o.mesh].get() : nullptr);
        else jo["mesh"] = o.mesh;
        if (o.linear != glm::mat3(1.0f)) {
          json l = json::array();
          for (int r = 0; r < 3; ++r) {
            for (int c = 0; c < 3; ++c) l.push_back(jnum(o.linear[c][r]));  // row-major; glm is m[column][row]
          }
          jo["linear"] = std::move(l);
        }
        break;
      }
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
