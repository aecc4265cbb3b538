// libFuzzer target: a submission's whole path up to the queue: sniff the
// encoding, decode, key it (SHA-256 of the canonical scene), build the
// render-ready World, and trace a corner of the image through tone mapping,
// where UBSan watches every float-to-integer conversion.

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <string_view>
#include <vector>

#include "api/http/job_service.h"
#include "api/codecs/scene_codec.h"
#include "core/image/image.h"
#include "core/render/renderer.h"
#include "core/accel/world.h"
#include "fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view body(reinterpret_cast<const char*>(data), size);
  rt::api::DecodeOptions opt;
  opt.limits = rt::fuzz::small_limits();
  const rt::api::SceneDecode d = rt::api::decode_scene(body, rt::api::sniff_encoding(body), opt);
  if (!d.ok()) return 0;
  const rt::Scene& scene = *d.scene;
  rt::RenderOptions ro;
  ro.threads = 1;
  const std::string key = rt::api::scene_key(scene, ro);
  if (key.size() != 64) rt::fuzz::property_failed("the scene key is not 64 hex digits", key);

  const rt::World world(scene);
  const int w = std::min(scene.width, 4), h = std::min(scene.height, 4);
  rt::HdrImage hdr;
  hdr.width = w;
  hdr.height = h;
  hdr.rgb.assign(static_cast<std::size_t>(w) * h * 3, 0.0f);
  const rt::PixelRect rect{scene.width / 2 - w / 2, scene.height / 2 - h / 2, scene.width / 2 - w / 2 + w,
                           scene.height / 2 - h / 2 + h};
  (void)rt::render_rect(world, ro, rect, rt::SampleRange{}, hdr.rgb.data(), static_cast<std::size_t>(w) * 3);
  const rt::Image8 ldr = rt::to_8bit(hdr, scene.integrator);
  if (ldr.rgb.size() != hdr.rgb.size()) rt::fuzz::property_failed("to_8bit changed the pixel count");
  return 0;
}
