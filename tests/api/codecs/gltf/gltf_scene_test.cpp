// The glTF decoder (api/codecs/gltf/gltf_scene.cpp, SCENE.md §6): the mapping on small
// glTFs built here (JSON with data: URIs), every bad input's error and where
// it points, the file-system rules, and Debian's assimp-testmodels glTF2 tree.

#include <gtest/gtest.h>

#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include <glm/gtc/matrix_transform.hpp>
#include <nlohmann/json.hpp>

#include "api/codecs/base64.h"
#include "api/codecs/gltf/gltf_scene.h"
#include "api/codecs/scene_codec.h"

namespace {

using nlohmann::json;
namespace fs = std::filesystem;
using rt::api::DecodeOptions;
using rt::api::SceneDecode;

// A binary buffer assembled in the test: floats and integers appended in order.
struct Bytes {
  std::string data;
  std::size_t add_floats(std::initializer_list<float> v) {
    const std::size_t at = data.size();
    for (float f : v) data.append(reinterpret_cast<const char*>(&f), sizeof f);
    return at;
  }
  template <typename T>
  std::size_t add_ints(std::initializer_list<T> v) {
    const std::size_t at = data.size();
    for (T x : v) data.append(reinterpret_cast<const char*>(&x), sizeof x);
    while (data.size() % 4 != 0) data.push_back('\0');
    return at;
  }
};

// One triangle (0,0,0) (1,0,0) (0,1,0), 16-bit indexed, in node 0; the
// document is returned for each test to change.
json one_triangle(bool indexed = true) {
  Bytes b;
  const std::size_t pos = b.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0});
  const std::size_t idx = b.add_ints<std::uint16_t>({0, 1, 2});
  json doc = {
      {"asset", {{"version", "2.0"}}},
      {"scene", 0},
      {"scenes", json::array({{{"nodes", {0}}}})},
      {"nodes", json::array({{{"mesh", 0}}})},
      {"meshes", json::array({{{"primitives", json::array({{{"attributes", {{"POSITION", 0}}}, {"indices", 1}}})}}})},
      {"buffers", json::array({{{"byteLength", b.data.size()},
                                {"uri", "data:application/octet-stream;base64," + rt::api::base64_encode(b.data)}}})},
      {"bufferViews", json::array({{{"buffer", 0}, {"byteOffset", pos}, {"byteLength", 36}},
                                   {{"buffer", 0}, {"byteOffset", idx}, {"byteLength", 6}}})},
      {"accessors", json::array({{{"bufferView", 0}, {"componentType", 5126}, {"count", 3}, {"type", "VEC3"}},
                                 {{"bufferView", 1}, {"componentType", 5123}, {"count", 3}, {"type", "SCALAR"}}})},
  };
  if (!indexed) doc["meshes"][0]["primitives"][0].erase("indices");
  return doc;
}

DecodeOptions sized(int w = 64, int h = 32) {
  DecodeOptions o;
  o.overrides.width = w;
  o.overrides.height = h;
  return o;
}

SceneDecode decode(const json& doc, const DecodeOptions& o = sized(), rt::api::GltfFileLog* log = nullptr) {
  return rt::api::decode_gltf_scene(doc.dump(), o, log);
}

std::string all_errors(const SceneDecode& d) {
  std::string s;
  for (const auto& e : d.errors) s += rt::api::describe(e) + "\n";
  return s;
}

// The first error's pointer, and that its message mentions `word`.
void expect_error(const SceneDecode& d, const std::string& pointer, const std::string& word = "") {
  ASSERT_FALSE(d.ok()) << "decoded, expected an error at " << pointer;
  ASSERT_FALSE(d.errors.empty());
  EXPECT_EQ(d.errors.front().pointer, pointer) << all_errors(d);
  if (!word.empty()) {
    EXPECT_NE(d.errors.front().message.find(word), std::string::npos) << all_errors(d);
  }
}

bool has_warning(const SceneDecode& d, const std::string& word) {
  for (const auto& w : d.warnings)
    if (rt::api::describe(w).find(word) != std::string::npos) return true;
  return false;
}

// A GLB container around a JSON document and a BIN chunk.
std::string glb(const json& doc, const std::string& bin) {
  std::string j = doc.dump();
  while (j.size() % 4 != 0) j.push_back(' ');
  std::string b = bin;
  while (b.size() % 4 != 0) b.push_back('\0');
  std::string out = "glTF";
  const auto u32 = [&](std::uint32_t v) { out.append(reinterpret_cast<const char*>(&v), 4); };
  u32(2);
  u32(static_cast<std::uint32_t>(12 + 8 + j.size() + (b.empty() ? 0 : 8 + b.size())));
  u32(static_cast<std::uint32_t>(j.size()));
  u32(0x4E4F534A);
  out += j;
  if (!b.empty()) {
    u32(static_cast<std::uint32_t>(b.size()));
    u32(0x004E4942);
    out += b;
  }
  return out;
}

// one_triangle() as a GLB: its buffer is the BIN chunk.
std::string one_triangle_glb() {
  json doc = one_triangle();
  const std::string bin = *rt::api::base64_decode(doc["buffers"][0]["uri"].get<std::string>());
  doc["buffers"][0].erase("uri");
  return glb(doc, bin);
}

TEST(GltfScene, OneIndexedTriangle) {
  const SceneDecode d = decode(one_triangle());
  ASSERT_TRUE(d.ok()) << all_errors(d);
  const rt::Scene& s = *d.scene;
  EXPECT_EQ(s.width, 64);
  EXPECT_EQ(s.height, 32);
  ASSERT_EQ(s.meshes.size(), 1u);
  EXPECT_EQ(s.meshes[0]->positions.size(), 3u);
  EXPECT_EQ(s.meshes[0]->indices, (std::vector<std::uint32_t>{0, 1, 2}));
  ASSERT_EQ(s.objects.size(), 1u);
  EXPECT_EQ(s.objects[0].shape, rt::ShapeType::mesh);
  // glTF's default material (metallicFactor 1): metallic, white.
  EXPECT_EQ(s.objects[0].material, rt::Material::metallic);
  // No camera and no light: a framing camera and a light from it, with warnings.
  EXPECT_TRUE(has_warning(d, "no perspective camera"));
  EXPECT_TRUE(has_warning(d, "no light"));
  ASSERT_EQ(s.lights.size(), 1u);
  EXPECT_EQ(s.lights[0].direction, -s.camera.forward);
}

TEST(GltfScene, NonIndexedAndGlbAndEightAndThirtyTwoBitIndices) {
  const SceneDecode flat = decode(one_triangle(false));
  ASSERT_TRUE(flat.ok()) << all_errors(flat);
  EXPECT_EQ(flat.scene->meshes[0]->indices, (std::vector<std::uint32_t>{0, 1, 2}));

  const SceneDecode g = rt::api::decode_gltf_scene(one_triangle_glb(), sized());
  ASSERT_TRUE(g.ok()) << all_errors(g);
  EXPECT_EQ(g.scene->meshes[0]->indices, (std::vector<std::uint32_t>{0, 1, 2}));

  for (int type : {5121, 5125}) {
    Bytes b;
    b.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0});
    const std::size_t idx = type == 5121 ? b.add_ints<std::uint8_t>({2, 1, 0}) : b.add_ints<std::uint32_t>({2, 1, 0});
    json doc = one_triangle();
    doc["buffers"][0] = {{"byteLength", b.data.size()},
                         {"uri", "data:application/octet-stream;base64," + rt::api::base64_encode(b.data)}};
    doc["bufferViews"][1] = {{"buffer", 0}, {"byteOffset", idx}, {"byteLength", type == 5121 ? 3 : 12}};
    doc["accessors"][1]["componentType"] = type;
    const SceneDecode d = decode(doc);
    ASSERT_TRUE(d.ok()) << type << ": " << all_errors(d);
    EXPECT_EQ(d.scene->meshes[0]->indices, (std::vector<std::uint32_t>{2, 1, 0})) << type;
  }
}

// Node TRS composed with its parent's, non-uniform scale included, lands in
// Object::linear and position with rotation identity.
TEST(GltfScene, NodeTransformsComposeWithNonUniformScale) {
  json doc = one_triangle();
  doc["scenes"][0]["nodes"] = {1};
  doc["nodes"] = json::array({{{"mesh", 0}, {"translation", {1, 2, 3}}, {"scale", {2, 3, 4}}},
                              {{"children", {0}},
                               {"rotation", {0, 0.7071067811865476, 0, 0.7071067811865476}},  // 90 deg about +Y
                               {"translation", {10, 0, 0}}}});
  const SceneDecode d = decode(doc);
  ASSERT_TRUE(d.ok()) << all_errors(d);
  const rt::Object& o = d.scene->objects.at(0);
  glm::dmat4 parent = glm::translate(glm::dmat4(1.0), glm::dvec3(10, 0, 0)) *
                      glm::rotate(glm::dmat4(1.0), 3.14159265358979323846 / 2, glm::dvec3(0, 1, 0));
  glm::dmat4 child = glm::translate(glm::dmat4(1.0), glm::dvec3(1, 2, 3)) * glm::scale(glm::dmat4(1.0), glm::dvec3(2, 3, 4));
  const glm::dmat4 world = parent * child;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r) EXPECT_NEAR(o.linear[c][r], world[c][r], 1e-6) << c << "," << r;
  EXPECT_NEAR(o.position.x, world[3][0], 1e-5);
  EXPECT_NEAR(o.position.y, world[3][1], 1e-5);
  EXPECT_NEAR(o.position.z, world[3][2], 1e-5);
  EXPECT_EQ(o.rotation, glm::quat(1, 0, 0, 0));
  // The world image of local (1, 0, 0): scaled by 2 along x, turned to -z, moved.
  const glm::vec3 p = o.position + o.linear * glm::vec3(1, 0, 0);
  EXPECT_NEAR(p.x, 10 + 3, 1e-5);
  EXPECT_NEAR(p.y, 2, 1e-5);
  EXPECT_NEAR(p.z, -1 - 2, 1e-5);
}

TEST(GltfScene, MatrixNodeAndSharedMesh) {
  json doc = one_triangle();
  doc["scenes"][0]["nodes"] = {0, 1};
  doc["nodes"] = json::array({{{"mesh", 0}},
                              {{"mesh", 0}, {"matrix", {2, 0, 0, 0, 0, 2, 0, 0, 0, 0, 2, 0, 5, 6, 7, 1}}}});
  const SceneDecode d = decode(doc);
  ASSERT_TRUE(d.ok()) << all_errors(d);
  ASSERT_EQ(d.scene->objects.size(), 2u);
  EXPECT_EQ(d.scene->meshes.size(), 1u);  // stored once, placed twice
  EXPECT_EQ(d.scene->objects[1].mesh, 0u);
  EXPECT_EQ(d.scene->objects[1].linear, glm::mat3(2.0f));
  EXPECT_EQ(d.scene->objects[1].position, glm::vec3(5, 6, 7));
}

TEST(GltfScene, CameraFovFromYfovAndAspect) {
  json doc = one_triangle();
  doc["cameras"] = json::array({{{"type", "perspective"}, {"perspective", {{"yfov", 0.5}, {"znear", 0.1}}}}});
  doc["scenes"][0]["nodes"] = {0, 1};
  doc["nodes"].push_back({{"camera", 0}, {"translation", {0, 0, 5}}, {"rotation", {0, 0.7071067811865476, 0, 0.7071067811865476}}});
  const SceneDecode d = decode(doc, sized(200, 100));
  ASSERT_TRUE(d.ok()) << all_errors(d);
  const rt::Camera& c = d.scene->camera;
  EXPECT_NEAR(c.fov_x, 2 * std::atan(std::tan(0.25) * 2.0), 1e-6);
  EXPECT_EQ(c.position, glm::vec3(0, 0, 5));
  // -Z turned 90 degrees about +Y looks along -X; +Y stays up; right is -Z.
  EXPECT_NEAR(c.forward.x, -1, 1e-6);
  EXPECT_NEAR(c.up.y, 1, 1e-6);
  EXPECT_NEAR(c.right.z, -1, 1e-6);
  EXPECT_FALSE(has_warning(d, "no perspective camera"));
}

TEST(GltfScene, MaterialRules) {
  json doc = one_triangle();
  doc["meshes"][0]["primitives"] = json::array();
  const json mats = json::array({
      {{"pbrMetallicRoughness", {{"baseColorFactor", {0.5, 0.6, 0.7, 0.5}}}}, {"extensions", {{"KHR_materials_ior", {{"ior", 1.33}}}}}},
      {{"pbrMetallicRoughness", {{"baseColorFactor", {0.2, 0.3, 0.4, 1.0}}, {"metallicFactor", 0.5}}}},
      {{"pbrMetallicRoughness", {{"metallicFactor", 0.0}}}, {"emissiveFactor", {1, 0.5, 0.25}},
       {"extensions", {{"KHR_materials_emissive_strength", {{"emissiveStrength", 4.0}}}}}},
      {{"pbrMetallicRoughness", {{"baseColorFactor", {1, 1, 1, 0.9}}}}},
  });
  doc["materials"] = mats;
  for (int k = 0; k < 4; ++k) doc["meshes"][0]["primitives"].push_back({{"attributes", {{"POSITION", 0}}}, {"indices", 1}, {"material", k}});
  const SceneDecode d = decode(doc);
  ASSERT_TRUE(d.ok()) << all_errors(d);
  const auto& o = d.scene->objects;
  ASSERT_EQ(o.size(), 4u);
  EXPECT_EQ(o[0].material, rt::Material::dielectric);
  EXPECT_FLOAT_EQ(o[0].ior, 1.33f);
  EXPECT_EQ(o[0].color, glm::vec3(0.5f, 0.6f, 0.7f));
  EXPECT_EQ(o[1].material, rt::Material::metallic);
  EXPECT_EQ(o[1].color, glm::vec3(0.2f, 0.3f, 0.4f));
  EXPECT_EQ(o[2].material, rt::Material::diffuse);
  EXPECT_EQ(o[2].emission, glm::vec3(4.0f, 2.0f, 1.0f));
  EXPECT_EQ(o[3].material, rt::Material::dielectric);
  EXPECT_FLOAT_EQ(o[3].ior, 1.5f);
  // Emission: no default light is added, and with no light the scene is path traced.
  EXPECT_TRUE(d.scene->lights.empty());
  EXPECT_EQ(d.scene->integrator, rt::Integrator::path);
  EXPECT_EQ(d.scene->meshes.size(), 4u);  // one Mesh per primitive
}

TEST(GltfScene, PunctualLights) {
  json doc = one_triangle();
  doc["extensionsUsed"] = {"KHR_lights_punctual"};
  doc["extensions"] = {{"KHR_lights_punctual",
                        {{"lights", json::array({{{"type", "point"}, {"color", {1, 0.5, 0.25}}, {"intensity", 8}},
                                                 {{"type", "directional"}, {"intensity", 2}},
                                                 {{"type", "spot"}, {"intensity", 3}, {"spot", json::object()}}})}}}};
  doc["scenes"][0]["nodes"] = {0, 1, 2, 3};
  doc["nodes"].push_back({{"translation", {1, 2, 3}}, {"extensions", {{"KHR_lights_punctual", {{"light", 0}}}}}});
  doc["nodes"].push_back({{"rotation", {-0.7071067811865476, 0, 0, 0.7071067811865476}},  // -Z turned to -Y: shines down
                          {"extensions", {{"KHR_lights_punctual", {{"light", 1}}}}}});
  doc["nodes"].push_back({{"extensions", {{"KHR_lights_punctual", {{"light", 2}}}}}});
  const SceneDecode d = decode(doc);
  ASSERT_TRUE(d.ok()) << all_errors(d);
  const auto& l = d.scene->lights;
  ASSERT_EQ(l.size(), 3u);
  EXPECT_EQ(l[0].type, rt::LightType::point);
  EXPECT_EQ(l[0].position, glm::vec3(1, 2, 3));
  EXPECT_EQ(l[0].intensity, glm::vec3(8, 4, 2));
  EXPECT_EQ(l[0].attenuation, glm::vec3(0, 0, 1));
  EXPECT_EQ(l[1].type, rt::LightType::directional);
  EXPECT_NEAR(l[1].direction.y, 1, 1e-6);  // towards the light: up
  EXPECT_EQ(l[1].intensity, glm::vec3(2));
  EXPECT_EQ(l[2].type, rt::LightType::point);
  EXPECT_TRUE(has_warning(d, "spot light"));
  EXPECT_FALSE(has_warning(d, "no light"));
  EXPECT_EQ(d.scene->integrator, rt::Integrator::whitted);
}

TEST(GltfScene, OptionsAreTheRenderSettings) {
  DecodeOptions o = sized();
  o.overrides.samples = 7;
  o.overrides.ray_depth = 3;
  o.overrides.background = glm::vec3(0.1f, 0.2f, 0.3f);
  o.overrides.ambient = glm::vec3(0.5f);
  o.overrides.integrator = rt::Integrator::path;
  const SceneDecode d = decode(one_triangle(), o);
  ASSERT_TRUE(d.ok()) << all_errors(d);
  EXPECT_EQ(d.scene->samples, 7);
  EXPECT_EQ(d.scene->ray_depth, 3);
  EXPECT_EQ(d.scene->background, glm::vec3(0.1f, 0.2f, 0.3f));
  EXPECT_EQ(d.scene->ambient, glm::vec3(0.5f));
  EXPECT_EQ(d.scene->integrator, rt::Integrator::path);

  const SceneDecode none = decode(one_triangle(), DecodeOptions{});
  ASSERT_FALSE(none.ok());
  EXPECT_NE(none.errors.front().message.find("width and height"), std::string::npos);
  DecodeOptions big = sized(20000, 10);
  const SceneDecode over = decode(one_triangle(), big);
  ASSERT_FALSE(over.ok());
  EXPECT_TRUE(over.over_limit);
}

// ---- bad input: each error names its glTF JSON pointer ----

TEST(GltfSceneErrors, IndexOutOfRange) {
  json doc = one_triangle();
  Bytes b;
  b.add_floats({0, 0, 0, 1, 0, 0, 0, 1, 0});
  b.add_ints<std::uint16_t>({0, 1, 3});
  doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + rt::api::base64_encode(b.data);
  expect_error(decode(doc), "/accessors/1", "index 2 is 3");
}

TEST(GltfSceneErrors, AccessorPastItsBufferView) {
  json doc = one_triangle();
  doc["accessors"][0]["count"] = 4;
  expect_error(decode(doc), "/accessors/0/count", "past the end");
  doc = one_triangle();
  doc["accessors"][0]["byteOffset"] = 40;
  expect_error(decode(doc), "/accessors/0/byteOffset");
  doc = one_triangle();
  doc["accessors"][0]["count"] = 4000000000LL;  // absurd: refused before anything is allocated
  expect_error(decode(doc), "/accessors/0/count");
}

TEST(GltfSceneErrors, BufferViewPastItsBuffer) {
  json doc = one_triangle();
  doc["bufferViews"][0]["byteLength"] = 400;
  expect_error(decode(doc), "/bufferViews/0/byteLength", "past the end of buffer 0");
  doc = one_triangle();
  doc["bufferViews"][1]["byteOffset"] = 1ULL << 62;
  expect_error(decode(doc), "/bufferViews/1/byteLength");
}

TEST(GltfSceneErrors, WrongComponentTypes) {
  json doc = one_triangle();
  doc["accessors"][0]["componentType"] = 5123;
  expect_error(decode(doc), "/accessors/0/componentType", "POSITION");
  doc = one_triangle();
  doc["accessors"][1]["componentType"] = 5126;
  expect_error(decode(doc), "/accessors/1/componentType", "indices");
  doc = one_triangle();
  doc["accessors"][0]["type"] = "VEC2";
  expect_error(decode(doc), "/accessors/0/type", "VEC3");
}

TEST(GltfSceneErrors, NonFinitePositions) {
  json doc = one_triangle();
  Bytes b;
  b.add_floats({0, 0, 0, 1, NAN, 0, 0, 1, 0});
  b.add_ints<std::uint16_t>({0, 1, 2});
  doc["buffers"][0]["uri"] = "data:application/octet-stream;base64," + rt::api::base64_encode(b.data);
  expect_error(decode(doc), "/accessors/0", "POSITION 1");
}

TEST(GltfSceneErrors, NodeCycleAndSecondParentAndDepth) {
  json doc = one_triangle();
  doc["nodes"] = json::array({{{"mesh", 0}, {"children", {1}}}, {{"children", {0}}}});
  expect_error(decode(doc), "/nodes/1/children/0", "second time");
  doc["nodes"] = json::array({{{"mesh", 0}, {"children", {1, 1}}}, json::object()});
  expect_error(decode(doc), "/nodes/0/children/1", "second time");
  json deep = json::array();
  for (int i = 0; i < 300; ++i) deep.push_back({{"children", {i + 1}}});
  deep.push_back({{"mesh", 0}});
  doc["nodes"] = deep;
  expect_error(decode(doc), "/nodes/255/children/0", "deeper");
  doc = one_triangle();
  doc["nodes"][0]["children"] = {7};
  expect_error(decode(doc), "/nodes/0/children/0", "does not exist");
}

TEST(GltfSceneErrors, IndicesNotAMultipleOfThreeAndMissingThings) {
  json doc = one_triangle();
  doc["accessors"][1]["count"] = 2;
  expect_error(decode(doc), "/accessors/1/count", "multiple of 3");
  doc = one_triangle();
  doc["meshes"][0]["primitives"][0]["material"] = 3;
  expect_error(decode(doc), "/meshes/0/primitives/0/material");
  doc = one_triangle();
  doc["meshes"][0]["primitives"][0]["attributes"]["POSITION"] = 9;
  expect_error(decode(doc), "/meshes/0/primitives/0/attributes/POSITION");
  doc = one_triangle();
  doc["accessors"][0]["bufferView"] = 5;
  expect_error(decode(doc), "/accessors/0/bufferView");
  doc = one_triangle();
  doc.erase("scenes");
  expect_error(decode(doc), "/scenes");
  doc = one_triangle();
  doc["scene"] = "hello";
  expect_error(decode(doc), "/scene");
}

TEST(GltfSceneErrors, TooManyTrianglesBeforeAllocating) {
  json doc = one_triangle();
  doc["scenes"][0]["nodes"] = {0, 1, 2};
  doc["nodes"] = json::array({{{"mesh", 0}}, {{"mesh", 0}}, {{"mesh", 0}}});
  DecodeOptions o = sized();
  o.limits.max_triangles = 2;  // three placements of one triangle
  const SceneDecode d = decode(doc, o);
  ASSERT_FALSE(d.ok());
  EXPECT_TRUE(d.over_limit);
  EXPECT_NE(d.errors.front().message.find("limit of 2"), std::string::npos) << all_errors(d);
}

TEST(GltfSceneErrors, TruncatedGlb) {
  const std::string good = one_triangle_glb();
  ASSERT_TRUE(rt::api::decode_gltf_scene(good, sized()).ok());
  for (std::size_t cut : {std::size_t{3}, std::size_t{11}, std::size_t{16}, good.size() - 30, good.size() - 1}) {
    const SceneDecode d = rt::api::decode_gltf_scene(good.substr(0, cut), sized());
    ASSERT_FALSE(d.ok()) << cut;
    EXPECT_NE(rt::api::describe(d.errors.front()).find(cut < 4 ? "glTF" : "GLB"), std::string::npos)
        << cut << ": " << all_errors(d);
  }
  // The header's length agrees, but the BIN chunk claims more than there is.
  std::string lying = good;
  const std::size_t json_len = static_cast<unsigned char>(good[12]) | static_cast<unsigned char>(good[13]) << 8;
  lying[20 + json_len] = static_cast<char>(0x7F);
  lying[20 + json_len + 1] = static_cast<char>(0x7F);
  const SceneDecode d = rt::api::decode_gltf_scene(lying, sized());
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.errors.front().message.find("truncated"), std::string::npos) << all_errors(d);
  // A GLB buffer with no uri and no BIN chunk.
  json doc = one_triangle();
  doc["buffers"][0].erase("uri");
  expect_error(rt::api::decode_gltf_scene(glb(doc, ""), sized()), "/buffers/0");
}

TEST(GltfSceneErrors, NotJson) {
  const SceneDecode d = rt::api::decode_gltf_scene("{\"asset\": ", sized());
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.errors.front().message.find("JSON"), std::string::npos);
}

// ---- the file system: an upload never opens a file ----

TEST(GltfSceneFiles, ExternalUrisAreRefusedWithoutOpeningAnything) {
  for (const std::string uri : {"../../etc/passwd", "/proc/self/environ", "/etc/passwd", "file:///etc/passwd",
                                "http://example.com/a.bin", "box.bin", "data:text/plain;base64,AAAA"}) {
    json doc = one_triangle();
    doc["buffers"][0]["uri"] = uri;
    doc["buffers"][0]["byteLength"] = 16;
    rt::api::GltfFileLog log;
    const SceneDecode d = decode(doc, sized(), &log);
    expect_error(d, "/buffers/0/uri");
    EXPECT_EQ(log.opens, 0) << uri;
    EXPECT_EQ(log.lookups, 0) << uri;
    // The same in a GLB.
    rt::api::GltfFileLog glb_log;
    expect_error(rt::api::decode_gltf_scene(glb(doc, std::string(16, '\0')), sized(), &glb_log), "/buffers/0/uri");
    EXPECT_EQ(glb_log.opens, 0) << uri;
  }
}

TEST(GltfSceneFiles, ResourceDirReadsBesideTheSceneOnly) {
  const fs::path dir = fs::temp_directory_path() / ("rt-gltf-test-" + std::to_string(::getpid()));
  fs::create_directories(dir / "sub");
  json doc = one_triangle();
  const std::string bin = *rt::api::base64_decode(doc["buffers"][0]["uri"].get<std::string>());
  std::ofstream(dir / "sub" / "tri.bin", std::ios::binary) << bin;
  DecodeOptions o = sized();
  o.resource_dir = dir.string();
  doc["buffers"][0]["uri"] = "sub/tri.bin";
  rt::api::GltfFileLog log;
  const SceneDecode d = decode(doc, o, &log);
  EXPECT_TRUE(d.ok()) << all_errors(d);
  EXPECT_EQ(log.opens, 1);
  for (const std::string uri : {"../tri.bin", "sub/../../etc/passwd", "/etc/passwd", "%2e%2e/etc/passwd"}) {
    doc["buffers"][0]["uri"] = uri;
    rt::api::GltfFileLog l2;
    expect_error(decode(doc, o, &l2), "/buffers/0/uri");
    EXPECT_EQ(l2.opens, 0) << uri;
  }
  doc["buffers"][0]["uri"] = "missing.bin";
  const SceneDecode missing = decode(doc, o);
  ASSERT_FALSE(missing.ok());
  EXPECT_NE(all_errors(missing).find("missing.bin"), std::string::npos) << all_errors(missing);
  fs::remove_all(dir);
}

// ---- Debian's assimp-testmodels ----

const fs::path kModels = "/usr/share/assimp/models/glTF2";

std::string read_file(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

SceneDecode decode_model(const std::string& rel, bool with_dir) {
  DecodeOptions o = sized();
  if (with_dir) o.resource_dir = (kModels / rel).parent_path().string();
  return rt::api::decode_gltf_scene(read_file(kModels / rel), o);
}

TEST(GltfSceneModels, ValidModelsWithTrianglesDecode) {
  if (!fs::exists(kModels)) GTEST_SKIP() << "assimp-testmodels is not installed";
  for (const char* rel : {"2CylinderEngine-glTF-Binary/2CylinderEngine.glb", "BoxBadNormals-glTF-Binary/BoxBadNormals.glb",
                          "BoxTexcoords-glTF/boxTexcoords.gltf", "BoxTextured-glTF-Binary/BoxTextured.glb",
                          "BoxTextured-glTF-Embedded/BoxTextured.gltf", "BoxTextured-glTF/BoxTextured.gltf",
                          "BoxTextured-glTF-pbrSpecularGlossiness/BoxTextured.gltf",
                          "BoxTextured-glTF-techniqueWebGL/BoxTextured.gltf", "ClearCoat-glTF/ClearCoatTest.gltf",
                          "cameras/Cameras.gltf", "glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf",
                          "simple_skin/simple_skin.gltf", "textureTransform/TextureTransformTest.gltf",
                          "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_06.gltf",
                          "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_13.gltf",
                          "issue_3269/texcoord_crash.gltf"}) {
    const SceneDecode d = decode_model(rel, true);
    EXPECT_TRUE(d.ok()) << rel << ":\n" << all_errors(d);
    if (d.ok()) {
      EXPECT_FALSE(d.scene->objects.empty()) << rel;
    }
  }
}

TEST(GltfSceneModels, BrokenModelsGetTheirError) {
  if (!fs::exists(kModels)) GTEST_SKIP() << "assimp-testmodels is not installed";
  const std::vector<std::pair<const char*, const char*>> cases = {
      {"IndexOutOfRange/IndexOutOfRange.gltf", "/accessors/"},
      {"IndexOutOfRange/AllIndicesOutOfRange.gltf", "/accessors/"},
      {"RecursiveNodes/RecursiveNodes.gltf", "/nodes/1/children/0"},
      {"MissingBin/BoxTextured.gltf", "/buffers/0/uri"},
      {"BoxWithInfinites-glTF-Binary/BoxWithInfinites.glb", "/accessors/"},
      {"IncorrectVertexArrays/Cube.gltf", "/accessors/"},
      {"SchemaFailures/sceneWrongType.gltf", "/scene"},
      {"TestNoRootNode/NoScene.gltf", "/scenes"},
      {"TestNoRootNode/SceneWithoutNodes.gltf", "/scenes/0/nodes"},
      {"wrongTypes/badArray.gltf", "/meshes/0/primitives"},
      {"wrongTypes/badObject.gltf", "/materials/0/pbrMetallicRoughness"},
      {"wrongTypes/badString.gltf", "/scenes/0/name"},
      {"wrongTypes/badUint.gltf", "/materials/0/pbrMetallicRoughness/baseColorTexture/index"},
      {"wrongTypes/badNumber.gltf", "/materials/0/normalTexture"},
      {"wrongTypes/badExtension.gltf", "/materials/0/pbrMetallicRoughness/baseColorTexture/extensions/KHR_texture_transform"},
      {"draco/2CylinderEngine.gltf", "/extensionsRequired/0"},
  };
  for (const auto& [rel, pointer] : cases) {
    const SceneDecode d = decode_model(rel, true);
    ASSERT_FALSE(d.ok()) << rel << " decoded";
    ASSERT_FALSE(d.errors.empty()) << rel;
    EXPECT_FALSE(d.errors.front().message.empty()) << rel;
    EXPECT_EQ(d.errors.front().pointer.rfind(pointer, 0), 0u) << rel << ":\n" << all_errors(d);
  }
}

TEST(GltfSceneModels, OverHttpTheirBinFilesAreNotRead) {
  if (!fs::exists(kModels)) GTEST_SKIP() << "assimp-testmodels is not installed";
  rt::api::GltfFileLog log;
  const SceneDecode d = rt::api::decode_gltf_scene(read_file(kModels / "BoxTextured-glTF/BoxTextured.gltf"), sized(), &log);
  expect_error(d, "/buffers/0/uri", "names a file");
  EXPECT_EQ(log.opens, 0);
}

TEST(SceneCodec, SniffsGlbAndMapsExtensions) {
  EXPECT_EQ(rt::api::sniff_encoding(one_triangle_glb()), rt::api::SceneEncoding::gltf);
  EXPECT_EQ(rt::api::encoding_from_path("a/b.GLB"), rt::api::SceneEncoding::gltf);
  EXPECT_EQ(rt::api::encoding_from_path("b.gltf"), rt::api::SceneEncoding::gltf);
  EXPECT_EQ(rt::api::encoding_from_path("b.json"), rt::api::SceneEncoding::json);
  EXPECT_FALSE(rt::api::encoding_from_path("b.scene").has_value());
  const SceneDecode d = rt::api::decode_scene(one_triangle().dump(), rt::api::SceneEncoding::gltf, sized(8, 8));
  EXPECT_TRUE(d.ok()) << all_errors(d);
}

}  // namespace

// ---- through rt-render (the CLI reads .bin files beside the scene) ----

struct CliRun {
  int exit_code = -1;
  std::string err;
};

CliRun rt_render(const std::string& args) {
  const std::string err_file = (fs::temp_directory_path() / ("rt-gltf-cli-" + std::to_string(::getpid()) + ".err")).string();
  const int status = std::system((std::string(RT_RENDER_BIN) + " " + args + " 2>" + err_file).c_str());
  CliRun r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  r.err = read_file(err_file);
  fs::remove(err_file);
  return r;
}

// Pixels of a binary PPM that are not black (the default background).
int lit_pixels(const std::string& ppm) {
  std::istringstream in(ppm);
  std::string magic;
  int w = 0, h = 0, maxval = 0;
  in >> magic >> w >> h >> maxval;
  in.get();
  if (magic != "P6" || w <= 0 || h <= 0) return -1;
  std::string px(static_cast<std::size_t>(w) * h * 3, '\0');
  in.read(px.data(), static_cast<std::streamsize>(px.size()));
  int lit = 0;
  for (std::size_t i = 0; i + 2 < px.size(); i += 3) lit += (px[i] | px[i + 1] | px[i + 2]) != 0 ? 1 : 0;
  return lit;
}

TEST(GltfSceneCli, ValidModelsRenderThroughTheCli) {
  if (!fs::exists(kModels)) GTEST_SKIP() << "assimp-testmodels is not installed";
  const fs::path out = fs::temp_directory_path() / ("rt-gltf-cli-" + std::to_string(::getpid()) + ".ppm");
  for (const char* rel : {"2CylinderEngine-glTF-Binary/2CylinderEngine.glb", "BoxBadNormals-glTF-Binary/BoxBadNormals.glb",
                          "BoxTexcoords-glTF/boxTexcoords.gltf", "BoxTextured-glTF-Binary/BoxTextured.glb",
                          "BoxTextured-glTF-Embedded/BoxTextured.gltf", "BoxTextured-glTF/BoxTextured.gltf",
                          "BoxTextured-glTF-pbrSpecularGlossiness/BoxTextured.gltf",
                          "BoxTextured-glTF-techniqueWebGL/BoxTextured.gltf", "ClearCoat-glTF/ClearCoatTest.gltf",
                          "cameras/Cameras.gltf", "glTF-Sample-Models/AnimatedMorphCube-glTF/AnimatedMorphCube.gltf",
                          "simple_skin/simple_skin.gltf", "textureTransform/TextureTransformTest.gltf",
                          "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_06.gltf",
                          "glTF-Asset-Generator/Mesh_PrimitiveMode/Mesh_PrimitiveMode_13.gltf",
                          "issue_3269/texcoord_crash.gltf"}) {
    // Flat: a pixel is its object's colour, so a hit shows whatever the
    // material (glTF's default one is a white mirror, black on a black sky).
    const CliRun r = rt_render((kModels / rel).string() + " " + out.string() + " --size 32x24 --threads 2 --integrator flat");
    EXPECT_EQ(r.exit_code, 0) << rel << "\n" << r.err;
    EXPECT_GT(lit_pixels(read_file(out)), 0) << rel << ": nothing but background";
    const CliRun whitted = rt_render((kModels / rel).string() + " " + out.string() + " --size 32x24 --threads 2");
    EXPECT_EQ(whitted.exit_code, 0) << rel << "\n" << whitted.err;
  }
  fs::remove(out);
}

TEST(GltfSceneCli, BrokenModelsExitTwoNamingThePointer) {
  if (!fs::exists(kModels)) GTEST_SKIP() << "assimp-testmodels is not installed";
  const fs::path out = fs::temp_directory_path() / ("rt-gltf-cli-bad-" + std::to_string(::getpid()) + ".png");
  for (const auto& [rel, pointer] : std::vector<std::pair<const char*, const char*>>{
           {"IndexOutOfRange/IndexOutOfRange.gltf", "error: /accessors/0: index 0 is 255"},
           {"MissingBin/BoxTextured.gltf", "error: /buffers/0/uri"},
           {"RecursiveNodes/RecursiveNodes.gltf", "error: /nodes/1/children/0"}}) {
    const CliRun r = rt_render((kModels / rel).string() + " " + out.string() + " --size 32x24");
    EXPECT_EQ(r.exit_code, 2) << rel << "\n" << r.err;
    EXPECT_NE(r.err.find(pointer), std::string::npos) << rel << "\n" << r.err;
  }
  EXPECT_FALSE(fs::exists(out));
  const CliRun nosize = rt_render((kModels / "BoxTextured-glTF-Binary/BoxTextured.glb").string() + " " + out.string());
  EXPECT_EQ(nosize.exit_code, 2);
  EXPECT_NE(nosize.err.find("--size"), std::string::npos) << nosize.err;
}
