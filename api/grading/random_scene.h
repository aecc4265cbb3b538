#pragma once
// Random course scenes in the style of the course's grading bot: random
// cameras, lights, primitives, materials, IORs, rotations (w of either
// sign) and the format noise its scenes carry (comment lines, unknown
// commands, extra trailing arguments). The text is a pure function of
// (homework, seed, kRandomSceneVersion): no platform RNG, no locale.
//   homework 1: flat (no lights), ellipsoids, boxes, planes;
//   homework 2: Whitted: lights, ambient, RAY_DEPTH, metals and dielectrics;
//   homework 3: path tracing: SAMPLES, EMISSION, no lights;
//   homework 5: homework 3 with TRIANGLE primitives.

#include <cstdint>
#include <optional>
#include <string>

namespace rt::api {

// Bumped whenever the same (homework, seed) would give different bytes.
inline constexpr int kRandomSceneVersion = 1;

[[nodiscard]] bool random_scene_homework_supported(int homework);

// The scene as course text; its first line is a comment naming the
// generator version, homework and seed. nullopt for an unsupported homework.
[[nodiscard]] std::optional<std::string> random_scene(int homework, std::uint64_t seed);

}  // namespace rt::api
