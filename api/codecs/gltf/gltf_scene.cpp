#include "api/codecs/gltf/gltf_scene.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <initializer_list>
#include <map>
#include <set>
#include <utility>

#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat4x4.hpp>

#include "api/codecs/scene_checks.h"

namespace rt::api {
namespace {

// glTF node trees are a handful of levels deep; this bounds the walk (and the
// error) for a hostile one.
constexpr int kMaxNodeDepth = 256;

SceneIssue issue(std::string pointer, std::string message) {
  SceneIssue i;
  i.pointer = std::move(pointer);
  i.message = std::move(message);
  return i;
}

std::string num(std::size_t v) { return std::to_string(v); }

const char* type_name(int t) {
  switch (t) {
    case TINYGLTF_TYPE_SCALAR: return "SCALAR";
    case TINYGLTF_TYPE_VEC2: return "VEC2";
    case TINYGLTF_TYPE_VEC3: return "VEC3";
    case TINYGLTF_TYPE_VEC4: return "VEC4";
    case TINYGLTF_TYPE_MAT2: return "MAT2";
    case TINYGLTF_TYPE_MAT3: return "MAT3";
    case TINYGLTF_TYPE_MAT4: return "MAT4";
    default: return "an unknown type";
  }
}

std::size_t component_count(int t) {
  switch (t) {
    case TINYGLTF_TYPE_SCALAR: return 1;
    case TINYGLTF_TYPE_VEC2: return 2;
    case TINYGLTF_TYPE_VEC3: return 3;
    case TINYGLTF_TYPE_VEC4: return 4;
    case TINYGLTF_TYPE_MAT2: return 4;
    case TINYGLTF_TYPE_MAT3: return 9;
    case TINYGLTF_TYPE_MAT4: return 16;
    default: return 0;
  }
}

std::size_t component_bytes(int c) {
  switch (c) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE: return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: return 2;
    case TINYGLTF_COMPONENT_TYPE_INT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT: return 4;
    case TINYGLTF_COMPONENT_TYPE_DOUBLE: return 8;
    default: return 0;
  }
}

const char* mode_name(int mode) {
  switch (mode) {
    case TINYGLTF_MODE_POINTS: return "POINTS";
    case TINYGLTF_MODE_LINE: return "LINES";
    case TINYGLTF_MODE_LINE_LOOP: return "LINE_LOOP";
    case TINYGLTF_MODE_LINE_STRIP: return "LINE_STRIP";
    case TINYGLTF_MODE_TRIANGLE_STRIP: return "TRIANGLE_STRIP";
    case TINYGLTF_MODE_TRIANGLE_FAN: return "TRIANGLE_FAN";
    default: return "unknown";
  }
}

bool finite3(const glm::vec3& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }

std::string vec_text(const glm::vec3& v) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%g, %g, %g)", static_cast<double>(v.x), static_cast<double>(v.y),
                static_cast<double>(v.z));
  return buf;
}

// An accessor's elements, checked to lie inside their buffer.
struct View {
  const unsigned char* data = nullptr;
  std::size_t count = 0, stride = 0;
  int component = 0;
  int accessor = -1;
};

// A primitive as pass 1 finds it: what it would cost and where its data is.
struct PrimInfo {
  bool usable = false;
  std::size_t triangles = 0;
  View positions;
  std::optional<View> normals, indices;
  std::string at;  // /meshes/m/primitives/p
};

struct MaterialInfo {
  glm::vec3 color{1.0f};
  Material material = Material::metallic;  // glTF's default material: metallicFactor 1
  float ior = 1.5f;
  glm::vec3 emission{0.0f};
};

struct Placement {
  int node = -1, mesh = -1;
  glm::dmat4 world{1.0};
};

class Decoder {
 public:
  Decoder(const tinygltf::Model& m, const DecodeOptions& opt, SceneDecode& out) : m_(m), opt_(opt), out_(out) {}

  void run() {
    if (!image_settings()) return;
    if (!walk_nodes()) return;
    if (!count_and_check()) return;
    if (!build_objects()) return;
    if (!place_camera()) return;
    if (!add_lights()) return;
    if (!skipped_attributes_.empty()) {
      std::string names;
      for (const auto& n : skipped_attributes_) names += (names.empty() ? "" : ", ") + n;
      warn("/meshes", "attributes " + names + " are skipped (only POSITION and NORMAL are read)");
    }
    out_.scene = std::move(scene_);
  }

 private:
  void error(std::string at, std::string msg) { out_.errors.push_back(issue(std::move(at), std::move(msg))); }
  void over(std::string at, std::string msg) {
    error(std::move(at), std::move(msg));
    out_.over_limit = true;
  }
  void warn(std::string at, std::string msg) { out_.warnings.push_back(issue(std::move(at), std::move(msg))); }

  // Width, height and the render settings: options, since a glTF has none.
  bool image_settings() {
    const SceneOverrides& o = opt_.overrides;
    const SceneLimits& l = opt_.limits;
    if (!o.width || !o.height) {
      SceneIssue i = issue("", "a glTF scene needs the image size from the request: width and height "
                               "(?width=&height= over HTTP, --size WxH for rt-render)");
      i.scene_wide = true;
      out_.errors.push_back(std::move(i));
      return false;
    }
    const auto check = [&](const char* name, std::int64_t v, std::int64_t hi) {
      if (v < 1) error("", std::string(name) + " must be at least 1");
      else if (v > hi) over("", std::string(name) + " " + std::to_string(v) + " exceeds the limit of " + std::to_string(hi));
    };
    check("width", *o.width, l.max_width);
    check("height", *o.height, l.max_height);
    if (out_.errors.empty()) check("width x height", std::int64_t{*o.width} * *o.height, l.max_pixels);
    if (o.samples) check("samples", *o.samples, l.max_samples);
    if (o.ray_depth) check("ray_depth", *o.ray_depth, l.max_ray_depth);
    for (const auto& c : {o.background, o.ambient}) {
      if (c && !(finite3(*c) && c->x >= 0 && c->y >= 0 && c->z >= 0)) error("", "colours must be finite and >= 0");
    }
    if (!out_.errors.empty()) return false;
    scene_.width = *o.width;
    scene_.height = *o.height;
    scene_.samples = o.samples.value_or(1);
    scene_.ray_depth = o.ray_depth.value_or(8);
    scene_.background = o.background.value_or(glm::vec3(0.0f));
    scene_.ambient = o.ambient.value_or(glm::vec3(0.0f));
    scene_.integrator = o.integrator.value_or(Integrator::whitted);
    return true;
  }

  // A node's own transform: its matrix, or T * R * S.
  std::optional<glm::dmat4> local_transform(int n) {
    const tinygltf::Node& node = m_.nodes[static_cast<std::size_t>(n)];
    const std::string at = "/nodes/" + std::to_string(n);
    const auto all_finite = [](const std::vector<double>& v) {
      return std::all_of(v.begin(), v.end(), [](double d) { return checks::finite_float(d).empty(); });
    };
    if (!node.matrix.empty()) {
      if (node.matrix.size() != 16 || !all_finite(node.matrix)) {
        error(at + "/matrix", "must be 16 finite numbers");
        return std::nullopt;
      }
      glm::dmat4 mat(1.0);
      for (int c = 0; c < 4; ++c)
        for (int r = 0; r < 4; ++r) mat[c][r] = node.matrix[static_cast<std::size_t>(4 * c + r)];  // column-major
      return mat;
    }
    glm::dvec3 t(0.0), s(1.0);
    glm::dquat q(1.0, 0.0, 0.0, 0.0);
    if (!node.translation.empty()) {
      if (node.translation.size() != 3 || !all_finite(node.translation)) {
        error(at + "/translation", "must be 3 finite numbers");
        return std::nullopt;
      }
      t = {node.translation[0], node.translation[1], node.translation[2]};
    }
    if (!node.rotation.empty()) {
      if (node.rotation.size() != 4 || !all_finite(node.rotation)) {
        error(at + "/rotation", "must be 4 finite numbers (a quaternion x, y, z, w)");
        return std::nullopt;
      }
      q = glm::dquat(node.rotation[3], node.rotation[0], node.rotation[1], node.rotation[2]);
      const double len = glm::length(q);
      if (!(len > 0.0)) {
        error(at + "/rotation", "must not be the zero quaternion");
        return std::nullopt;
      }
      q /= len;
    }
    if (!node.scale.empty()) {
      if (node.scale.size() != 3 || !all_finite(node.scale)) {
        error(at + "/scale", "must be 3 finite numbers");
        return std::nullopt;
      }
      s = {node.scale[0], node.scale[1], node.scale[2]};
    }
    glm::dmat4 r = glm::mat4_cast(q);
    glm::dmat4 out(1.0);
    for (int c = 0; c < 3; ++c) out[c] = r[c] * s[c];
    out[3] = glm::dvec4(t, 1.0);
    return out;
  }

  // The default scene's node tree, parents' transforms composed; each node
  // reached once (a second visit is a cycle or a second parent).
  bool walk_nodes() {
    if (m_.scenes.empty()) {
      error("/scenes", "the glTF has no scene to render");
      return false;
    }
    int s = m_.defaultScene;
    if (s < 0) s = 0;
    if (static_cast<std::size_t>(s) >= m_.scenes.size()) {
      error("/scene", "scene " + std::to_string(s) + " does not exist (there are " + num(m_.scenes.size()) + ")");
      return false;
    }
    const tinygltf::Scene& sc = m_.scenes[static_cast<std::size_t>(s)];
    if (sc.nodes.empty()) {
      error("/scenes/" + std::to_string(s) + "/nodes", "the default scene has no nodes");
      return false;
    }
    std::vector<char> seen(m_.nodes.size(), 0);
    struct Item {
      int node;
      glm::dmat4 parent;
      int depth;
      std::string from;  // the pointer that names this node
    };
    std::vector<Item> stack;
    for (std::size_t i = sc.nodes.size(); i-- > 0;) {
      stack.push_back({sc.nodes[i], glm::dmat4(1.0), 0, "/scenes/" + std::to_string(s) + "/nodes/" + num(i)});
    }
    while (!stack.empty()) {
      Item it = std::move(stack.back());
      stack.pop_back();
      if (it.node < 0 || static_cast<std::size_t>(it.node) >= m_.nodes.size()) {
        error(it.from, "node " + std::to_string(it.node) + " does not exist (there are " + num(m_.nodes.size()) + ")");
        return false;
      }
      const auto n = static_cast<std::size_t>(it.node);
      if (seen[n] != 0) {
        error(it.from, "node " + num(n) + " is reached a second time (a cycle, or a node with two parents)");
        return false;
      }
      if (it.depth >= kMaxNodeDepth) {
        error(it.from, "the node tree is deeper than " + std::to_string(kMaxNodeDepth) + " levels");
        return false;
      }
      seen[n] = 1;
      const auto local = local_transform(it.node);
      if (!local) return false;
      const glm::dmat4 world = it.parent * *local;
      const tinygltf::Node& node = m_.nodes[n];
      const std::string at = "/nodes/" + num(n);
      if (node.mesh >= 0) {
        if (static_cast<std::size_t>(node.mesh) >= m_.meshes.size()) {
          error(at + "/mesh", "mesh " + std::to_string(node.mesh) + " does not exist (there are " + num(m_.meshes.size()) + ")");
          return false;
        }
        placements_.push_back({it.node, node.mesh, world});
      }
      if (node.camera >= 0) {
        if (static_cast<std::size_t>(node.camera) >= m_.cameras.size()) {
          error(at + "/camera", "camera " + std::to_string(node.camera) + " does not exist");
          return false;
        }
        if (m_.cameras[static_cast<std::size_t>(node.camera)].type == "perspective" &&
            (camera_node_ < 0 || it.node < camera_node_)) {
          camera_node_ = it.node;
          camera_world_ = world;
        }
      }
      if (node.skin >= 0) warn(at + "/skin", "skinning is skipped (the mesh renders in its bind pose)");
      if (const auto e = node.extensions.find("KHR_lights_punctual"); e != node.extensions.end()) {
        const tinygltf::Value& light = e->second.Get("light");
        if (!light.IsNumber() || light.GetNumberAsInt() < 0 ||
            static_cast<std::size_t>(light.GetNumberAsInt()) >= m_.lights.size()) {
          error(at + "/extensions/KHR_lights_punctual/light", "must name one of the " + num(m_.lights.size()) +
                                                                  " lights of KHR_lights_punctual");
          return false;
        }
        light_nodes_.push_back({it.node, light.GetNumberAsInt(), world});
      }
      for (std::size_t c = node.children.size(); c-- > 0;) {
        stack.push_back({node.children[c], world, it.depth + 1, at + "/children/" + num(c)});
      }
    }
    return true;
  }

  // An accessor's elements of the wanted type, every byte of them inside
  // its buffer view and buffer (nothing is read yet).
  std::optional<View> accessor_view(int index, const std::string& ref, const char* what, int want_type,
                                    std::initializer_list<int> want_components) {
    if (index < 0 || static_cast<std::size_t>(index) >= m_.accessors.size()) {
      error(ref, "accessor " + std::to_string(index) + " does not exist (there are " + num(m_.accessors.size()) + ")");
      return std::nullopt;
    }
    const tinygltf::Accessor& a = m_.accessors[static_cast<std::size_t>(index)];
    const std::string at = "/accessors/" + std::to_string(index);
    if (a.sparse.isSparse) {
      error(at + "/sparse", std::string(what) + ": sparse accessors are not read");
      return std::nullopt;
    }
    if (a.type != want_type) {
      error(at + "/type", std::string(what) + " must be " + type_name(want_type) + ", not " + type_name(a.type));
      return std::nullopt;
    }
    if (std::find(want_components.begin(), want_components.end(), a.componentType) == want_components.end()) {
      std::string names;
      for (int c : want_components) names += (names.empty() ? "" : " or ") + std::to_string(c);
      error(at + "/componentType", std::string(what) + " must have componentType " + names + ", not " +
                                       std::to_string(a.componentType));
      return std::nullopt;
    }
    if (a.bufferView < 0 || static_cast<std::size_t>(a.bufferView) >= m_.bufferViews.size()) {
      error(at + "/bufferView", "buffer view " + std::to_string(a.bufferView) + " does not exist (there are " +
                                    num(m_.bufferViews.size()) + ")");
      return std::nullopt;
    }
    const tinygltf::BufferView& bv = m_.bufferViews[static_cast<std::size_t>(a.bufferView)];
    const std::string bat = "/bufferViews/" + std::to_string(a.bufferView);
    if (bv.buffer < 0 || static_cast<std::size_t>(bv.buffer) >= m_.buffers.size()) {
      error(bat + "/buffer", "buffer " + std::to_string(bv.buffer) + " does not exist (there are " + num(m_.buffers.size()) + ")");
      return std::nullopt;
    }
    const std::vector<unsigned char>& data = m_.buffers[static_cast<std::size_t>(bv.buffer)].data;
    if (bv.byteOffset > data.size() || bv.byteLength > data.size() - bv.byteOffset) {
      error(bat + "/byteLength", "the view (offset " + num(bv.byteOffset) + ", " + num(bv.byteLength) +
                                     " bytes) runs past the end of buffer " + std::to_string(bv.buffer) + " (" +
                                     num(data.size()) + " bytes)");
      return std::nullopt;
    }
    const std::size_t elem = component_bytes(a.componentType) * component_count(a.type);
    const std::size_t stride = bv.byteStride == 0 ? elem : bv.byteStride;
    if (stride < elem) {
      error(bat + "/byteStride", "a stride of " + num(stride) + " bytes is less than one " + num(elem) + "-byte element");
      return std::nullopt;
    }
    View v;
    v.count = a.count;
    v.stride = stride;
    v.component = a.componentType;
    v.accessor = index;
    if (a.count == 0) return v;
    if (a.byteOffset > bv.byteLength || elem > bv.byteLength - a.byteOffset) {
      error(at + "/byteOffset", "offset " + num(a.byteOffset) + " leaves no room for one element in buffer view " +
                                    std::to_string(a.bufferView) + " (" + num(bv.byteLength) + " bytes)");
      return std::nullopt;
    }
    const std::size_t room = bv.byteLength - a.byteOffset - elem;
    if (a.count - 1 > room / stride) {
      error(at + "/count", num(a.count) + " elements " + num(stride) + " bytes apart run past the end of buffer view " +
                               std::to_string(a.bufferView) + " (" + num(bv.byteLength) + " bytes from offset " +
                               num(a.byteOffset) + ")");
      return std::nullopt;
    }
    v.data = data.data() + bv.byteOffset + a.byteOffset;
    return v;
  }

  // Pass 1 over a primitive: checks its accessors and counts its triangles
  // (no allocation sized by the file). nullopt after an error.
  std::optional<PrimInfo> prim_info(int mesh, std::size_t p) {
    const auto key = std::make_pair(mesh, p);
    if (const auto it = prims_.find(key); it != prims_.end()) return it->second;
    const tinygltf::Primitive& prim = m_.meshes[static_cast<std::size_t>(mesh)].primitives[p];
    PrimInfo info;
    info.at = "/meshes/" + std::to_string(mesh) + "/primitives/" + num(p);
    const auto done = [&](PrimInfo i) {
      prims_.emplace(key, i);
      return std::optional<PrimInfo>(std::move(i));
    };
    if (prim.mode != TINYGLTF_MODE_TRIANGLES) {
      warn(info.at + "/mode", std::string("mode ") + std::to_string(prim.mode) + " (" + mode_name(prim.mode) +
                                  ") is skipped: only TRIANGLES (4) render");
      return done(info);
    }
    for (const auto& [name, index] : prim.attributes) {
      if (name != "POSITION" && name != "NORMAL") skipped_attributes_.insert(name.substr(0, 40));
    }
    if (!prim.targets.empty()) warn(info.at + "/targets", "morph targets are skipped");
    const auto pos = prim.attributes.find("POSITION");
    if (pos == prim.attributes.end()) {
      error(info.at + "/attributes", "a TRIANGLES primitive needs a POSITION attribute");
      return std::nullopt;
    }
    const auto positions =
        accessor_view(pos->second, info.at + "/attributes/POSITION", "POSITION", TINYGLTF_TYPE_VEC3, {TINYGLTF_COMPONENT_TYPE_FLOAT});
    if (!positions) return std::nullopt;
    info.positions = *positions;
    if (positions->count > std::numeric_limits<std::uint32_t>::max()) {
      over("/accessors/" + std::to_string(pos->second) + "/count", "more than 2^32 positions");
      return std::nullopt;
    }
    if (const auto nrm = prim.attributes.find("NORMAL"); nrm != prim.attributes.end()) {
      info.normals =
          accessor_view(nrm->second, info.at + "/attributes/NORMAL", "NORMAL", TINYGLTF_TYPE_VEC3, {TINYGLTF_COMPONENT_TYPE_FLOAT});
      if (!info.normals) return std::nullopt;
      if (info.normals->count != positions->count) {
        error(info.at + "/attributes/NORMAL", "accessor " + std::to_string(nrm->second) + " has " + num(info.normals->count) +
                                                  " normals for " + num(positions->count) + " positions");
        return std::nullopt;
      }
    }
    std::size_t corners = positions->count;
    int count_accessor = pos->second;
    if (prim.indices >= 0) {
      info.indices = accessor_view(prim.indices, info.at + "/indices", "indices", TINYGLTF_TYPE_SCALAR,
                                   {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                    TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT});
      if (!info.indices) return std::nullopt;
      corners = info.indices->count;
      count_accessor = prim.indices;
    }
    if (corners % 3 != 0) {
      error("/accessors/" + std::to_string(count_accessor) + "/count",
            num(corners) + " triangle corners are not a multiple of 3");
      return std::nullopt;
    }
    if (prim.material >= 0 && static_cast<std::size_t>(prim.material) >= m_.materials.size()) {
      error(info.at + "/material", "material " + std::to_string(prim.material) + " does not exist (there are " +
                                       num(m_.materials.size()) + ")");
      return std::nullopt;
    }
    info.triangles = corners / 3;
    info.usable = info.triangles > 0;
    if (!info.usable) warn(info.at, "the primitive has no triangles");
    return done(info);
  }

  // Objects and triangles in all, against the limits, before anything is built.
  bool count_and_check() {
    std::int64_t objects = 0, triangles = 0;
    for (const Placement& pl : placements_) {
      const auto& prims = m_.meshes[static_cast<std::size_t>(pl.mesh)].primitives;
      for (std::size_t p = 0; p < prims.size(); ++p) {
        const auto info = prim_info(pl.mesh, p);
        if (!info) return false;
        if (!info->usable) continue;
        ++objects;
        triangles += static_cast<std::int64_t>(info->triangles);
        if (objects > opt_.limits.max_objects) {
          over("/nodes/" + std::to_string(pl.node), "more than the limit of " + std::to_string(opt_.limits.max_objects) +
                                                        " objects (one per placed primitive)");
          return false;
        }
        if (triangles > opt_.limits.max_triangles) {
          over(info->at, "the scene's triangles (each mesh counted once per node that places it) exceed the limit of " +
                             std::to_string(opt_.limits.max_triangles));
          return false;
        }
      }
    }
    if (objects == 0) {
      error("/meshes", "the default scene has no TRIANGLES primitive to render");
      return false;
    }
    if (static_cast<std::int64_t>(light_nodes_.size()) > opt_.limits.max_lights) {
      over("/extensions/KHR_lights_punctual/lights", "more than the limit of " + std::to_string(opt_.limits.max_lights) + " lights");
      return false;
    }
    return true;
  }

  // Pass 2: a primitive's mesh, read and checked (finite positions, indices
  // in range), stored once however many nodes place it. nullopt after an error.
  std::optional<std::uint32_t> mesh_index(int mesh, std::size_t p, const PrimInfo& info) {
    const auto key = std::make_pair(mesh, p);
    if (const auto it = built_.find(key); it != built_.end()) return it->second;
    auto out = std::make_shared<Mesh>();
    const View& pv = info.positions;
    out->positions.resize(pv.count);
    for (std::size_t i = 0; i < pv.count; ++i) {
      float xyz[3];
      std::memcpy(xyz, pv.data + i * pv.stride, sizeof xyz);
      const glm::vec3 v(xyz[0], xyz[1], xyz[2]);
      if (!finite3(v)) {
        error("/accessors/" + std::to_string(pv.accessor), "POSITION " + num(i) + " is " + vec_text(v) + ", not finite");
        return std::nullopt;
      }
      out->positions[i] = v;
    }
    if (info.normals) {
      const View& nv = *info.normals;
      out->normals.resize(nv.count);
      for (std::size_t i = 0; i < nv.count; ++i) {
        float xyz[3];
        std::memcpy(xyz, nv.data + i * nv.stride, sizeof xyz);
        const glm::vec3 v(xyz[0], xyz[1], xyz[2]);
        if (!finite3(v) || !checks::nonzero(v)) {
          warn("/accessors/" + std::to_string(nv.accessor), "NORMAL " + num(i) + " is " + vec_text(v) +
                                                                ": the primitive is shaded flat, its normals skipped");
          out->normals.clear();
          break;
        }
        out->normals[i] = v;
      }
    }
    if (info.indices) {
      const View& iv = *info.indices;
      out->indices.resize(iv.count);
      for (std::size_t i = 0; i < iv.count; ++i) {
        const unsigned char* src = iv.data + i * iv.stride;
        std::uint32_t k = 0;
        if (iv.component == TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE) {
          k = *src;
        } else if (iv.component == TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT) {
          std::uint16_t s = 0;
          std::memcpy(&s, src, sizeof s);
          k = s;
        } else {
          std::memcpy(&k, src, sizeof k);
        }
        if (k >= pv.count) {
          error("/accessors/" + std::to_string(iv.accessor), "index " + num(i) + " is " + std::to_string(k) + ", past the " +
                                                                 num(pv.count) + " positions of accessor " +
                                                                 std::to_string(pv.accessor));
          return std::nullopt;
        }
        out->indices[i] = k;
      }
    } else {
      out->indices.resize(pv.count);
      for (std::size_t i = 0; i < pv.count; ++i) out->indices[i] = static_cast<std::uint32_t>(i);
    }
    glm::vec3 lo(std::numeric_limits<float>::max()), hi(-std::numeric_limits<float>::max());
    for (const glm::vec3& v : out->positions) {
      lo = glm::min(lo, v);
      hi = glm::max(hi, v);
    }
    const auto index = static_cast<std::uint32_t>(scene_.meshes.size());
    scene_.meshes.push_back(std::move(out));
    mesh_bounds_.emplace_back(lo, hi);
    built_.emplace(key, index);
    return index;
  }

  std::optional<MaterialInfo> material(int index) {
    MaterialInfo mi;
    if (index < 0) return mi;
    if (const auto it = materials_.find(index); it != materials_.end()) return it->second;
    const tinygltf::Material& mat = m_.materials[static_cast<std::size_t>(index)];
    const std::string at = "/materials/" + std::to_string(index);
    const auto& pbr = mat.pbrMetallicRoughness;
    const auto finite_all = [](const std::vector<double>& v) {
      return std::all_of(v.begin(), v.end(), [](double d) { return checks::finite_float(d).empty(); });
    };
    if (pbr.baseColorFactor.size() != 4 || !finite_all(pbr.baseColorFactor)) {
      error(at + "/pbrMetallicRoughness/baseColorFactor", "must be 4 finite numbers");
      return std::nullopt;
    }
    if (mat.emissiveFactor.size() != 3 || !finite_all(mat.emissiveFactor)) {
      error(at + "/emissiveFactor", "must be 3 finite numbers");
      return std::nullopt;
    }
    if (!checks::finite_float(pbr.metallicFactor).empty()) {
      error(at + "/pbrMetallicRoughness/metallicFactor", "must be a finite number");
      return std::nullopt;
    }
    const auto& f = pbr.baseColorFactor;
    mi.color = glm::vec3(static_cast<float>(f[0]), static_cast<float>(f[1]), static_cast<float>(f[2]));
    if (f[3] < 1.0) {
      mi.material = Material::dielectric;
      if (const auto e = mat.extensions.find("KHR_materials_ior"); e != mat.extensions.end() && e->second.Has("ior")) {
        const tinygltf::Value& v = e->second.Get("ior");
        const double ior = v.IsNumber() ? v.GetNumberAsDouble() : -1.0;
        if (!(checks::finite_float(ior).empty() && ior > 0.0)) {
          error(at + "/extensions/KHR_materials_ior/ior", "must be a finite number greater than 0");
          return std::nullopt;
        }
        mi.ior = static_cast<float>(ior);
      }
    } else {
      mi.material = pbr.metallicFactor > 0.0 ? Material::metallic : Material::diffuse;
    }
    double strength = 1.0;
    if (const auto e = mat.extensions.find("KHR_materials_emissive_strength");
        e != mat.extensions.end() && e->second.Has("emissiveStrength")) {
      const tinygltf::Value& v = e->second.Get("emissiveStrength");
      strength = v.IsNumber() ? v.GetNumberAsDouble() : -1.0;
      if (!(checks::finite_float(strength).empty() && strength >= 0.0)) {
        error(at + "/extensions/KHR_materials_emissive_strength/emissiveStrength", "must be a finite number >= 0");
        return std::nullopt;
      }
    }
    mi.emission = glm::vec3(static_cast<float>(mat.emissiveFactor[0] * strength),
                            static_cast<float>(mat.emissiveFactor[1] * strength),
                            static_cast<float>(mat.emissiveFactor[2] * strength));
    if (!finite3(mi.emission) || mi.emission.x < 0 || mi.emission.y < 0 || mi.emission.z < 0 || mi.color.x < 0 ||
        mi.color.y < 0 || mi.color.z < 0) {
      error(at, "colour and emission must be finite and >= 0");
      return std::nullopt;
    }
    if (pbr.baseColorTexture.index >= 0 || pbr.metallicRoughnessTexture.index >= 0 || mat.normalTexture.index >= 0 ||
        mat.occlusionTexture.index >= 0 || mat.emissiveTexture.index >= 0) {
      warn(at, "textures are skipped (the material's factors are used)");
    }
    materials_.emplace(index, mi);
    return mi;
  }

  bool build_objects() {
    for (const Placement& pl : placements_) {
      const glm::mat3 linear(pl.world);
      const glm::vec3 position(pl.world[3]);
      const float det = glm::determinant(linear);
      const std::string at = "/nodes/" + std::to_string(pl.node);
      if (!std::isfinite(det) || !finite3(position) || !finite3(linear[0]) || !finite3(linear[1]) || !finite3(linear[2])) {
        error(at, "its world transform (composed with its parents') is not finite in 32-bit floats");
        return false;
      }
      if (det == 0.0f || !std::isnormal(det)) {
        warn(at, "its world transform is singular (a zero scale): its mesh is not rendered");
        continue;
      }
      const auto& prims = m_.meshes[static_cast<std::size_t>(pl.mesh)].primitives;
      for (std::size_t p = 0; p < prims.size(); ++p) {
        const auto info = prim_info(pl.mesh, p);
        if (!info) return false;
        if (!info->usable) continue;
        const auto mi = material(prims[p].material);
        if (!mi) return false;
        const auto mesh = mesh_index(pl.mesh, p, *info);
        if (!mesh) return false;
        Object o;
        o.shape = ShapeType::mesh;
        o.mesh = *mesh;
        o.linear = linear;
        o.position = position;
        o.color = mi->color;
        o.material = mi->material;
        o.ior = mi->ior;
        o.emission = mi->emission;
        scene_.objects.push_back(o);
        const auto [lo, hi] = mesh_bounds_[*mesh];
        for (int c = 0; c < 8; ++c) {
          const glm::vec3 corner((c & 1) != 0 ? hi.x : lo.x, (c & 2) != 0 ? hi.y : lo.y, (c & 4) != 0 ? hi.z : lo.z);
          const glm::vec3 w = position + linear * corner;
          bounds_lo_ = glm::min(bounds_lo_, w);
          bounds_hi_ = glm::max(bounds_hi_, w);
        }
      }
    }
    if (scene_.objects.empty()) {
      error("/nodes", "no node of the default scene places a mesh that can render");
      return false;
    }
    return true;
  }

  bool place_camera() {
    const double aspect = static_cast<double>(scene_.width) / scene_.height;
    Camera& cam = scene_.camera;
    if (camera_node_ < 0) {
      // Framing the bounds: looking along -Z from in front of them, a 45 degree
      // vertical field of view, the bounding sphere just inside the frame.
      constexpr double kFovY = 0.7853981633974483;
      const double fov_x = 2.0 * std::atan(std::tan(kFovY / 2.0) * aspect);
      const glm::vec3 centre = (bounds_lo_ + bounds_hi_) * 0.5f;
      float radius = glm::length(bounds_hi_ - bounds_lo_) * 0.5f;
      if (!(radius > 0.0f) || !std::isfinite(radius)) radius = 1.0f;
      const double half = std::min(fov_x, kFovY) / 2.0;
      const auto dist = static_cast<float>(radius / std::sin(half) * 1.05);
      cam.position = centre + glm::vec3(0.0f, 0.0f, dist);
      cam.right = {1.0f, 0.0f, 0.0f};
      cam.up = {0.0f, 1.0f, 0.0f};
      cam.forward = {0.0f, 0.0f, -1.0f};
      cam.fov_x = static_cast<float>(fov_x);
      if (!checks::fov(fov_x).empty() || !finite3(cam.position)) {
        error("", "no camera, and the scene's bounds cannot be framed");
        return false;
      }
      warn("/cameras", "no perspective camera: one looking along -Z frames the scene's bounds");
      return true;
    }
    const tinygltf::Node& node = m_.nodes[static_cast<std::size_t>(camera_node_)];
    const auto& persp = m_.cameras[static_cast<std::size_t>(node.camera)].perspective;
    const std::string at = "/cameras/" + std::to_string(node.camera) + "/perspective/yfov";
    if (!(persp.yfov > 0.0 && persp.yfov < 3.14159265358979323846)) {
      error(at, "must be between 0 and pi radians (exclusive)");
      return false;
    }
    const double fov_x = 2.0 * std::atan(std::tan(persp.yfov / 2.0) * aspect);
    if (const std::string why = checks::fov(fov_x); !why.empty()) {
      error(at, "with the image's aspect ratio the horizontal field of view " + why);
      return false;
    }
    const glm::dmat3 l(camera_world_);
    const glm::dvec3 forward = l * glm::dvec3(0.0, 0.0, -1.0), up = l * glm::dvec3(0.0, 1.0, 0.0);
    const glm::dvec3 right = glm::cross(forward, up);
    const double fl = glm::length(forward), rl = glm::length(right);
    if (!(fl > 0.0 && rl > 0.0) || !std::isfinite(fl) || !std::isfinite(rl)) {
      error("/nodes/" + std::to_string(camera_node_), "the camera node's transform is singular");
      return false;
    }
    const glm::dvec3 f = forward / fl, r = right / rl;
    cam.position = glm::vec3(camera_world_[3]);
    cam.forward = glm::vec3(f);
    cam.right = glm::vec3(r);
    cam.up = glm::vec3(glm::cross(r, f));  // unit and square to both, whatever the node's scale or shear
    cam.fov_x = static_cast<float>(fov_x);
    return true;
  }

  bool add_lights() {
    for (const auto& ln : light_nodes_) {
      const tinygltf::Light& l = m_.lights[static_cast<std::size_t>(ln.mesh)];
      const std::string at = "/extensions/KHR_lights_punctual/lights/" + std::to_string(ln.mesh);
      glm::dvec3 colour(1.0);
      if (!l.color.empty()) {
        if (l.color.size() != 3) {
          error(at + "/color", "must be 3 numbers");
          return false;
        }
        colour = {l.color[0], l.color[1], l.color[2]};
      }
      const glm::vec3 intensity(colour * l.intensity);
      if (!finite3(intensity) || intensity.x < 0 || intensity.y < 0 || intensity.z < 0) {
        error(at, "colour x intensity must be finite and >= 0");
        return false;
      }
      Light out;
      out.intensity = intensity;
      if (l.type == "directional") {
        out.type = LightType::directional;
        const glm::dvec3 d = glm::dmat3(ln.world) * glm::dvec3(0.0, 0.0, 1.0);  // towards the light: -(-Z)
        if (!(glm::length(d) > 0.0) || !std::isfinite(glm::length(d))) {
          error("/nodes/" + std::to_string(ln.node), "the light node's transform is singular");
          return false;
        }
        out.direction = glm::vec3(glm::normalize(d));
      } else if (l.type == "point" || l.type == "spot") {
        if (l.type == "spot") warn(at, "a spot light renders as a point light (its cone is skipped)");
        out.type = LightType::point;
        out.position = glm::vec3(ln.world[3]);
        out.attenuation = {0.0f, 0.0f, 1.0f};  // inverse square, as KHR_lights_punctual defines it
        if (!finite3(out.position)) {
          error("/nodes/" + std::to_string(ln.node), "the light's position is not finite");
          return false;
        }
      } else {
        warn(at + "/type", "light type '" + l.type.substr(0, 40) + "' is skipped");
        continue;
      }
      scene_.lights.push_back(out);
    }
    const bool emits = std::any_of(scene_.objects.begin(), scene_.objects.end(),
                                   [](const Object& o) { return checks::nonzero(o.emission); });
    // Unless the request names one: emitters and no light are path traced
    // (the text format's rule, SCENE.md §8), the rest Whitted.
    if (!opt_.overrides.integrator) {
      scene_.integrator = emits && scene_.lights.empty() ? Integrator::path : Integrator::whitted;
    }
    if (scene_.lights.empty() && !emits) {
      Light l;
      l.type = LightType::directional;
      l.direction = -scene_.camera.forward;
      l.intensity = glm::vec3(1.0f);
      scene_.lights.push_back(l);
      warn("/extensions/KHR_lights_punctual", "no light and no emission: a directional light of intensity 1 "
                                              "shines from the camera");
    }
    return true;
  }

  const tinygltf::Model& m_;
  const DecodeOptions& opt_;
  SceneDecode& out_;
  Scene scene_;
  std::vector<Placement> placements_;
  std::vector<Placement> light_nodes_;  // mesh = the light's index
  int camera_node_ = -1;
  glm::dmat4 camera_world_{1.0};
  std::map<std::pair<int, std::size_t>, PrimInfo> prims_;
  std::map<std::pair<int, std::size_t>, std::uint32_t> built_;
  std::map<int, MaterialInfo> materials_;
  std::vector<std::pair<glm::vec3, glm::vec3>> mesh_bounds_;
  std::set<std::string> skipped_attributes_;
  glm::vec3 bounds_lo_{std::numeric_limits<float>::max()}, bounds_hi_{-std::numeric_limits<float>::max()};
};

}  // namespace

SceneDecode decode_gltf_scene(std::string_view bytes, const DecodeOptions& options, GltfFileLog* log) {
  SceneDecode out;
  try {
    GltfLoadOptions lo;
    lo.resource_dir = options.resource_dir;
    lo.log = log;
    tinygltf::Model model;
    if (!load_gltf_model(bytes, lo, model, out.errors, out.warnings)) return out;
    Decoder(model, options, out).run();
    if (!out.errors.empty()) out.scene.reset();
  } catch (const std::exception& e) {
    out.scene.reset();
    out.errors.push_back(issue("", std::string("glTF: ") + e.what()));
  }
  return out;
}

}  // namespace rt::api
