// libFuzzer target: TRIANGLE-heavy course text (homework 5), seeded with the
// practice5 scenes. Beyond the text target's properties: the triangle count
// stays within max_triangles, every triangle kept has an area (lenient
// reading drops the others), and the scene survives both codecs: text ->
// JSON -> scene gives the same canonical JSON, and text -> text the same text.

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

#include "api/codecs/scene_checks.h"
#include "api/codecs/scene_json.h"
#include "api/codecs/scene_text.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  rt::api::DecodeOptions opt;
  opt.limits = rt::fuzz::small_limits();
  rt::fuzz::decode_text_both_ways(text, opt, [&](const rt::Scene& scene) {
    std::int64_t triangles = 0, others = 0;
    for (const rt::Object& o : scene.objects) {
      if (o.shape != rt::ShapeType::triangle) {
        ++others;
        continue;
      }
      ++triangles;
      if (rt::api::checks::zero_area(o.vertices[0], o.vertices[1], o.vertices[2])) {
        rt::fuzz::property_failed("a zero-area triangle was kept");
      }
    }
    if (triangles > opt.limits.max_triangles) rt::fuzz::property_failed("more triangles than the limit");
    if (others > opt.limits.max_objects) rt::fuzz::property_failed("more objects than the limit");

    rt::fuzz::check_text_fixed_point(scene, opt);

    const std::string js = rt::api::encode_json_scene(scene).dump();
    const rt::api::SceneDecode from_json = rt::api::decode_json_scene(js, opt);
    if (!from_json.ok()) rt::fuzz::property_failed("the canonical JSON does not decode", js);
    if (rt::api::encode_json_scene(*from_json.scene).dump() != js) rt::fuzz::property_failed("JSON is not a fixed point", js);
  });
  return 0;
}
