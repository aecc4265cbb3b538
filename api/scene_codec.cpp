#include "api/scene_codec.h"

#include "api/scene_json.h"
#include "api/scene_text.h"

namespace rt::api {

SceneEncoding sniff_encoding(std::string_view body) {
  for (char c : body) {
    if (c == ' ' || c == '\t' || c == '\r' || c == '\n') continue;
    return c == '{' ? SceneEncoding::json : SceneEncoding::text;
  }
  return SceneEncoding::text;
}

SceneDecode decode_scene(std::string_view body, SceneEncoding encoding, const DecodeOptions& options) {
  return encoding == SceneEncoding::json ? decode_json_scene(body, options)
                                         : decode_text_scene(body, options);
}

}  // namespace rt::api
