// libFuzzer target: the course text scene parser, strict and lenient.
// Properties: errors and a scene are exclusive, every issue can be described,
// and an accepted scene written back out reads back to the same text.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include "api/scene_text.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  rt::api::DecodeOptions opt;
  opt.limits = rt::fuzz::small_limits();
  for (const bool strict : {false, true}) {
    opt.strict = strict;
    const rt::api::SceneDecode d = rt::api::decode_text_scene(text, opt);
    if (d.ok() == !d.errors.empty()) rt::fuzz::property_failed("a scene exactly when there are no errors");
    if (d.over_limit && d.errors.empty()) rt::fuzz::property_failed("over a limit without an error");
    for (const auto& e : d.errors) (void)rt::api::describe(e);
    for (const auto& w : d.warnings) (void)rt::api::describe(w);
    if (!d.ok()) continue;
    const std::string out = rt::api::encode_text_scene(*d.scene);
    const rt::api::SceneDecode again = rt::api::decode_text_scene(out, opt);
    if (!again.ok()) rt::fuzz::property_failed("the encoded scene does not decode", out);
    if (rt::api::encode_text_scene(*again.scene) != out) rt::fuzz::property_failed("encode/decode is not a fixed point", out);
  }
  return 0;
}
