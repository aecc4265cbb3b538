#pragma once
// How one grading case is judged: a candidate 8-bit image against the
// reference render, by the per-channel comparison and LDR-FLIP. No HTTP.

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "core/metrics/flip.h"
#include "core/image/image.h"
#include "core/metrics/image_compare.h"
#include "core/metrics/noise_compare.h"

namespace rt::api {

// A case passes when at most max_share_over of its pixels differ by more
// than `threshold` in some channel AND its FLIP mean is at most max_flip.
// The defaults accept a correct homework-2 render (float-level differences
// touch a handful of pixels by a few levels) and reject one darkened by 5 %
// (every pixel brighter than ~160 then moves by more than 8 levels).
//
// A path-traced reference is noisy, and so is a correct candidate: those
// cases are judged by the reference's noise instead (core/metrics/noise_compare.h).
// A case passes when at most max_share_blocks_over of its 8x8 block channels
// differ from the reference by more than noise_k standard deviations of the
// two images' noise AND the mean signed difference of every channel is
// within max_bias. Defaults: k = 4 leaves a block channel of a correct
// candidate over with probability ~6e-5 if the noise were normal; the 1 %
// share absorbs its heavier tails (a firefly, a pixel whose 64 samples all
// missed a small light); 1.5 levels is issue 13's |bias| bound at 64 samples
// (a render darkened by 5 % moves the bias by 5 % of the mean level).
struct GradingPolicy {
  int threshold = 8;              // 0..255
  double max_share_over = 0.001;  // 0..1
  double max_flip = 0.05;         // 0..1
  double noise_k = 4.0;                 // > 0, standard deviations
  double max_share_blocks_over = 0.01;  // 0..1
  double max_bias = 1.5;                // 0..255 units
};

// The policy from JSON (absent keys keep their defaults); an error names the
// JSON Pointer of the bad value, below `pointer`.
struct PolicyParse {
  GradingPolicy policy;
  std::string error;  // empty when valid
};
[[nodiscard]] PolicyParse parse_policy(const nlohmann::json& j, const std::string& pointer);
[[nodiscard]] nlohmann::json policy_to_json(const GradingPolicy& p);

struct CaseVerdict {
  bool passed = false;
  std::string reason;                  // why it failed, or "within the policy"
  std::optional<CompareResult> compare;  // absent when the sizes differ
  std::optional<NoiseCompareResult> noise;  // noise-aware cases (path-traced references)
  double flip_mean = 0.0;
  double flip_weighted_median = 0.0;
  double flip_max = 0.0;
  std::string diff_png;  // where the channels differ (empty when the sizes differ)
  std::string flip_png;  // the magma FLIP map
};

[[nodiscard]] CaseVerdict grade_images(const Image8& reference, const Image8& candidate, const GradingPolicy& policy);

// The same for a Monte Carlo reference with its mean (linear) and per-pixel
// variance of the mean (all the size of `reference`): judged by the noise
// policy; the per-pixel metrics and FLIP are reported, not judged.
[[nodiscard]] CaseVerdict grade_noisy(const Image8& reference, const HdrImage& mean, const HdrImage& variance,
                                      Integrator integrator, const Image8& candidate, const GradingPolicy& policy);

// The verdict's metrics as the report shows them (no links).
[[nodiscard]] nlohmann::json verdict_to_json(const CaseVerdict& v, const GradingPolicy& policy);

}  // namespace rt::api
