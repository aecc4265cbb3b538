#include "api/codecs/scene_codec.h"

#include <string>

#include "api/codecs/gltf/gltf_scene.h"
#include "api/codecs/scene_json.h"
#include "api/codecs/scene_text.h"

namespace rt::api {
namespace {

bool ends_with(std::string_view s, std::string_view suffix) {
  if (s.size() < suffix.size()) return false;
  for (std::size_t i = 0; i < suffix.size(); ++i) {
    const char c = s[s.size() - suffix.size() + i];
    if ((c >= 'A' && c <= 'Z' ? static_cast<char>(c - 'A' + 'a') : c) != suffix[i]) return false;
  }
  return true;
}

// The request's settings over a decoded text or JSON scene.
void apply_overrides(SceneDecode& d, const DecodeOptions& options) {
  const SceneOverrides& o = options.overrides;
  const SceneLimits& l = options.limits;
  const auto bad = [&](std::string message, bool over_limit) {
    SceneIssue i;
    i.message = std::move(message);
    i.scene_wide = true;
    d.errors.push_back(std::move(i));
    d.over_limit = d.over_limit || over_limit;
  };
  const auto check = [&](const char* name, std::int64_t v, std::int64_t hi) {
    if (v < 1) bad(std::string(name) + " must be at least 1", false);
    else if (v > hi) bad(std::string(name) + " " + std::to_string(v) + " exceeds the limit of " + std::to_string(hi), true);
  };
  Scene& s = *d.scene;
  if (o.width) check("width", *o.width, l.max_width);
  if (o.height) check("height", *o.height, l.max_height);
  if (o.samples) check("samples", *o.samples, l.max_samples);
  if (o.ray_depth) check("ray_depth", *o.ray_depth, l.max_ray_depth);
  if (d.errors.empty() && (o.width || o.height)) {
    check("width x height", std::int64_t{o.width.value_or(s.width)} * o.height.value_or(s.height), l.max_pixels);
  }
  if (!d.errors.empty()) {
    d.scene.reset();
    return;
  }
  if (o.width) s.width = *o.width;
  if (o.height) s.height = *o.height;
  if (o.samples) s.samples = *o.samples;
  if (o.ray_depth) s.ray_depth = *o.ray_depth;
  if (o.background) s.background = *o.background;
  if (o.ambient) s.ambient = *o.ambient;
  if (o.integrator) s.integrator = *o.integrator;
}

}  // namespace

SceneEncoding sniff_encoding(std::string_view body) {
  if (is_glb(body)) return SceneEncoding::gltf;
  for (char c : body) {
    if (c == ' ' || c == '\t' || c == '\r' || c == '\n') continue;
    return c == '{' ? SceneEncoding::json : SceneEncoding::text;
  }
  return SceneEncoding::text;
}

std::optional<SceneEncoding> encoding_from_path(std::string_view path) {
  if (ends_with(path, ".json")) return SceneEncoding::json;
  if (ends_with(path, ".txt")) return SceneEncoding::text;
  if (ends_with(path, ".gltf") || ends_with(path, ".glb")) return SceneEncoding::gltf;
  return std::nullopt;
}

SceneDecode decode_scene(std::string_view body, SceneEncoding encoding, const DecodeOptions& options) {
  if (encoding == SceneEncoding::gltf) return decode_gltf_scene(body, options);
  SceneDecode d = encoding == SceneEncoding::json ? decode_json_scene(body, options) : decode_text_scene(body, options);
  if (d.ok()) apply_overrides(d, options);
  return d;
}

}  // namespace rt::api
