#pragma once
// Shared by the fuzz targets: the limits they decode under (the server's
// defaults scaled down so that one input stays well under libFuzzer's 1 s
// timeout, with every check still reachable), a loud failure for a broken
// property, which libFuzzer records as a crash, and the properties every
// scene decode keeps. (Inline: a target that calls no decoder links none.)

#include <cstdio>
#include <cstdlib>
#include <string>
#include <string_view>

#include "api/codecs/scene_decode.h"
#include "api/codecs/scene_text.h"
#include "core/scene/limits.h"

namespace rt::fuzz {

inline SceneLimits small_limits() {
  SceneLimits l;
  l.max_width = 256;
  l.max_height = 256;
  l.max_pixels = 64 * 64;
  l.max_ray_depth = 8;  // the JSON default, which the canonical form writes
  l.max_objects = 64;
  l.max_triangles = 256;  // TRIANGLE primitives and mesh triangles: past the objects, still under 1 s
  l.max_lights = 8;
  return l;
}

[[noreturn]] inline void property_failed(const char* what, std::string_view detail = {}) {
  std::fprintf(stderr, "property failed: %s\n", what);
  std::fwrite(detail.data(), 1, detail.size(), stderr);  // may hold NUL bytes
  std::fputc('\n', stderr);
  std::abort();
}

// What every scene decode keeps: a scene exactly when there are no errors,
// and every error can be described.
inline void check_decode(const api::SceneDecode& d) {
  if (d.ok() == !d.errors.empty()) property_failed("a scene exactly when there are no errors");
  for (const auto& e : d.errors) (void)api::describe(e);
}

// Course text read leniently, then strictly (opt.strict set to each), each
// decode checked as above and beyond: over a limit only with an error, every
// warning describable. accepted(scene) runs on each scene read, while opt
// still holds the strictness it was read with.
template <class Accepted>
void decode_text_both_ways(std::string_view text, api::DecodeOptions& opt, Accepted&& accepted) {
  for (const bool strict : {false, true}) {
    opt.strict = strict;
    const api::SceneDecode d = api::decode_text_scene(text, opt);
    check_decode(d);
    if (d.over_limit && d.errors.empty()) property_failed("over a limit without an error");
    for (const auto& w : d.warnings) (void)api::describe(w);
    if (d.ok()) accepted(*d.scene);
  }
}

// An accepted scene written out as course text reads back (under opt) to
// the same text.
inline void check_text_fixed_point(const Scene& scene, const api::DecodeOptions& opt) {
  const std::string out = api::encode_text_scene(scene);
  const api::SceneDecode again = api::decode_text_scene(out, opt);
  if (!again.ok()) property_failed("the encoded scene does not decode", out);
  if (api::encode_text_scene(*again.scene) != out) property_failed("encode/decode is not a fixed point", out);
}

}  // namespace rt::fuzz
