#pragma once
// How one grading case is judged: a candidate 8-bit image against the
// reference render, by the per-channel comparison and LDR-FLIP. No HTTP.

#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "core/flip.h"
#include "core/image.h"
#include "core/image_compare.h"

namespace rt::api {

// A case passes when at most max_share_over of its pixels differ by more
// than `threshold` in some channel AND its FLIP mean is at most max_flip.
// The defaults accept a correct homework-2 render (float-level differences
// touch a handful of pixels by a few levels) and reject one darkened by 5 %
// (every pixel brighter than ~160 then moves by more than 8 levels).
struct GradingPolicy {
  int threshold = 8;              // 0..255
  double max_share_over = 0.001;  // 0..1
  double max_flip = 0.05;         // 0..1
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
  double flip_mean = 0.0;
  double flip_weighted_median = 0.0;
  double flip_max = 0.0;
  std::string diff_png;  // where the channels differ (empty when the sizes differ)
  std::string flip_png;  // the magma FLIP map
};

[[nodiscard]] CaseVerdict grade_images(const Image8& reference, const Image8& candidate, const GradingPolicy& policy);

// The verdict's metrics as the report shows them (no links).
[[nodiscard]] nlohmann::json verdict_to_json(const CaseVerdict& v, const GradingPolicy& policy);

}  // namespace rt::api
