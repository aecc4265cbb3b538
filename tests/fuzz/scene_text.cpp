// libFuzzer target: the course text scene parser, strict and lenient.
// Properties: errors and a scene are exclusive, every issue can be described,
// and an accepted scene written back out reads back to the same text.

#include <cstddef>
#include <cstdint>
#include <string_view>

#include "api/codecs/scene_text.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  rt::api::DecodeOptions opt;
  opt.limits = rt::fuzz::small_limits();
  rt::fuzz::decode_text_both_ways(text, opt, [&](const rt::Scene& scene) { rt::fuzz::check_text_fixed_point(scene, opt); });
  return 0;
}
