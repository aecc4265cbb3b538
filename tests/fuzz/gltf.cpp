// libFuzzer target: the glTF decoder (api/codecs/gltf/gltf_load.cpp, api/codecs/gltf/gltf_schema.cpp,
// api/codecs/gltf/gltf_scene.cpp): GLB chunks, the JSON's types, accessors against their
// buffers, the node tree. Properties: errors and a scene are exclusive; no
// file is ever looked up or opened (no resource directory, as over HTTP); an
// accepted scene holds only what a World may read (every index in range,
// finite positions, within the limits).

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string_view>

#include "api/codecs/gltf/gltf_scene.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes(reinterpret_cast<const char*>(data), size);
  rt::api::DecodeOptions opt;
  opt.limits = rt::fuzz::small_limits();
  opt.limits.max_triangles = 4096;
  opt.overrides.width = 32;
  opt.overrides.height = 24;
  rt::api::GltfFileLog log;
  const rt::api::SceneDecode d = rt::api::decode_gltf_scene(bytes, opt, &log);
  rt::fuzz::check_decode(d);
  if (log.lookups != 0 || log.opens != 0) rt::fuzz::property_failed("a file was looked up without a resource directory");
  if (!d.ok()) return 0;
  std::int64_t triangles = 0;
  for (const rt::Object& o : d.scene->objects) {
    if (o.shape != rt::ShapeType::mesh || o.mesh >= d.scene->meshes.size()) rt::fuzz::property_failed("a mesh object without its mesh");
    const rt::Mesh& m = *d.scene->meshes[o.mesh];
    triangles += static_cast<std::int64_t>(m.triangle_count());
    if (m.indices.size() % 3 != 0) rt::fuzz::property_failed("indices not a multiple of 3");
    for (std::uint32_t i : m.indices)
      if (i >= m.positions.size()) rt::fuzz::property_failed("an index past the positions");
    for (const auto& p : m.positions)
      if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(p.z)) rt::fuzz::property_failed("a position not finite");
    if (!m.normals.empty() && m.normals.size() != m.positions.size()) rt::fuzz::property_failed("normals not one per position");
  }
  if (triangles > opt.limits.max_triangles) rt::fuzz::property_failed("past max_triangles");
  if (static_cast<std::int64_t>(d.scene->objects.size()) > opt.limits.max_objects) rt::fuzz::property_failed("past max_objects");
  return 0;
}
