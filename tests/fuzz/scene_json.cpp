// libFuzzer target: the JSON scene parser (nesting and limit pre-scans, DOM,
// field checks). Properties as for the text parser: errors and a scene are
// exclusive, and an accepted scene's canonical JSON reads back to itself.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "api/codecs/scene_json.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  rt::api::DecodeOptions opt;
  opt.limits = rt::fuzz::small_limits();
  const rt::api::SceneDecode d = rt::api::decode_json_scene(text, opt);
  rt::fuzz::check_decode(d);
  if (!d.ok()) return 0;
  const std::string out = rt::api::encode_json_scene(*d.scene).dump();
  const rt::api::SceneDecode again = rt::api::decode_json_scene(out, opt);
  if (!again.ok()) rt::fuzz::property_failed("the canonical JSON does not decode", out);
  if (rt::api::encode_json_scene(*again.scene).dump() != out) rt::fuzz::property_failed("not a fixed point", out);
  return 0;
}
