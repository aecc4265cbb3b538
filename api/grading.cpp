#include "api/grading.h"

#include <cmath>
#include <cstdio>

#include "core/image_io.h"

namespace rt::api {

PolicyParse parse_policy(const nlohmann::json& j, const std::string& pointer) {
  PolicyParse out;
  if (j.is_null()) return out;
  if (!j.is_object()) {
    out.error = pointer + ": the policy must be an object";
    return out;
  }
  for (const auto& [key, v] : j.items()) {
    const std::string at = pointer + "/" + key;
    if (key == "threshold") {
      if (!v.is_number_integer() || v.get<std::int64_t>() < 0 || v.get<std::int64_t>() > 255) {
        out.error = at + ": must be an integer from 0 to 255";
        return out;
      }
      out.policy.threshold = v.get<int>();
    } else if (key == "max_share_over" || key == "max_flip") {
      if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < 0 || v.get<double>() > 1) {
        out.error = at + ": must be a number from 0 to 1";
        return out;
      }
      (key == "max_flip" ? out.policy.max_flip : out.policy.max_share_over) = v.get<double>();
    } else {
      out.error = at + ": unknown policy key (threshold, max_share_over, max_flip)";
      return out;
    }
  }
  return out;
}

nlohmann::json policy_to_json(const GradingPolicy& p) {
  return {{"threshold", p.threshold}, {"max_share_over", p.max_share_over}, {"max_flip", p.max_flip}};
}

namespace {
std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}
}  // namespace

CaseVerdict grade_images(const Image8& reference, const Image8& candidate, const GradingPolicy& policy) {
  CaseVerdict v;
  if (reference.width != candidate.width || reference.height != candidate.height) {
    v.reason = "the candidate is " + std::to_string(candidate.width) + "x" + std::to_string(candidate.height) +
               " but the reference is " + std::to_string(reference.width) + "x" + std::to_string(reference.height);
    return v;
  }
  v.compare = compare_images(candidate, reference, policy.threshold);
  const FlipResult f = flip(reference, candidate);
  v.flip_mean = f.mean;
  v.flip_weighted_median = f.weighted_median;
  v.flip_max = f.max;
  v.diff_png = encode_png(diff_image(candidate, reference, policy.threshold));
  v.flip_png = encode_png(flip_magma(f));
  const double share = v.compare->share_over();
  if (share > policy.max_share_over) {
    v.reason = fixed(100 * share, 3) + " % of the pixels differ by more than " + std::to_string(policy.threshold) +
               " (at most " + fixed(100 * policy.max_share_over, 3) + " % allowed)";
  } else if (f.mean > policy.max_flip) {
    v.reason = "FLIP " + fixed(f.mean, 4) + " is above the limit " + fixed(policy.max_flip, 4);
  } else {
    v.passed = true;
    v.reason = "within the policy";
  }
  return v;
}

nlohmann::json verdict_to_json(const CaseVerdict& v, const GradingPolicy& policy) {
  nlohmann::json j = {{"passed", v.passed}, {"reason", v.reason}};
  if (v.compare) {
    const CompareResult& c = *v.compare;
    j["mean_abs_diff"] = c.mean_abs_diff;
    j["max_abs_diff"] = c.max_abs_diff;
    j["rmse"] = c.rmse;
    j["psnr_db"] = std::isfinite(c.psnr_db) ? nlohmann::json(c.psnr_db) : nlohmann::json(nullptr);
    j["exact_share"] = c.share_exact();
    j["pixels_over"] = {{"threshold", policy.threshold}, {"count", c.pixels_over}, {"share", c.share_over()}};
    j["flip"] = v.flip_mean;
    j["flip_weighted_median"] = v.flip_weighted_median;
    j["flip_max"] = v.flip_max;
  }
  return j;
}

}  // namespace rt::api
