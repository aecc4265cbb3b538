#include "api/grading/grading.h"

#include <cmath>
#include <cstdio>

#include "core/image/image_io.h"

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
    } else if (key == "max_share_over" || key == "max_flip" || key == "max_share_blocks_over") {
      if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < 0 || v.get<double>() > 1) {
        out.error = at + ": must be a number from 0 to 1";
        return out;
      }
      (key == "max_flip"         ? out.policy.max_flip
       : key == "max_share_over" ? out.policy.max_share_over
                                 : out.policy.max_share_blocks_over) = v.get<double>();
    } else if (key == "noise_k") {
      if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() <= 0 || v.get<double>() > 100) {
        out.error = at + ": must be a number above 0, at most 100";
        return out;
      }
      out.policy.noise_k = v.get<double>();
    } else if (key == "max_bias") {
      if (!v.is_number() || !std::isfinite(v.get<double>()) || v.get<double>() < 0 || v.get<double>() > 255) {
        out.error = at + ": must be a number from 0 to 255";
        return out;
      }
      out.policy.max_bias = v.get<double>();
    } else {
      out.error = at + ": unknown policy key (threshold, max_share_over, max_flip, noise_k, max_share_blocks_over, "
                       "max_bias)";
      return out;
    }
  }
  return out;
}

nlohmann::json policy_to_json(const GradingPolicy& p) {
  return {{"threshold", p.threshold},   {"max_share_over", p.max_share_over},
          {"max_flip", p.max_flip},     {"noise_k", p.noise_k},
          {"max_share_blocks_over", p.max_share_blocks_over}, {"max_bias", p.max_bias}};
}

namespace {
std::string fixed(double v, int digits) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", digits, v);
  return buf;
}

// What every case reports whichever way it is judged: the compare metrics,
// FLIP and both maps; or, for a candidate of the wrong size, only the reason
// (no metrics; `compare` stays empty). Not yet passed.
CaseVerdict measure_case(const Image8& reference, const Image8& candidate, const GradingPolicy& policy) {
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
  return v;
}
}  // namespace

CaseVerdict grade_images(const Image8& reference, const Image8& candidate, const GradingPolicy& policy) {
  CaseVerdict v = measure_case(reference, candidate, policy);
  if (!v.compare) return v;
  const double share = v.compare->share_over();
  if (share > policy.max_share_over) {
    v.reason = fixed(100 * share, 3) + " % of the pixels differ by more than " + std::to_string(policy.threshold) +
               " (at most " + fixed(100 * policy.max_share_over, 3) + " % allowed)";
  } else if (v.flip_mean > policy.max_flip) {
    v.reason = "FLIP " + fixed(v.flip_mean, 4) + " is above the limit " + fixed(policy.max_flip, 4);
  } else {
    v.passed = true;
    v.reason = "within the policy";
  }
  return v;
}

CaseVerdict grade_noisy(const Image8& reference, const HdrImage& mean, const HdrImage& variance,
                        Integrator integrator, const Image8& candidate, const GradingPolicy& policy) {
  CaseVerdict v = measure_case(reference, candidate, policy);
  if (!v.compare) return v;
  v.noise = compare_with_noise(candidate, reference, mean, variance, integrator, policy.noise_k);
  const NoiseCompareResult& n = *v.noise;
  static constexpr const char* kChannel[] = {"red", "green", "blue"};
  int worst = 0;
  for (int c = 1; c < 3; ++c) {
    if (std::fabs(n.bias[c]) > std::fabs(n.bias[worst])) worst = c;
  }
  if (n.share_over() > policy.max_share_blocks_over) {
    v.reason = fixed(100 * n.share_over(), 2) + " % of the 8x8 block channels differ from the reference by more than " +
               fixed(policy.noise_k, 1) + " standard deviations of the noise (at most " +
               fixed(100 * policy.max_share_blocks_over, 2) + " % allowed)";
  } else if (std::fabs(n.bias[worst]) > policy.max_bias) {
    v.reason = std::string("the ") + kChannel[worst] + " channel is biased by " + fixed(n.bias[worst], 2) +
               " levels on average (at most " + fixed(policy.max_bias, 2) + " allowed)";
  } else {
    v.passed = true;
    v.reason = "within the noise of the reference";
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
  if (v.noise) {
    const NoiseCompareResult& n = *v.noise;
    j["graded_by"] = "noise";
    j["noise"] = {{"block_mad", n.block_mad},
                  {"noise_block_mad", n.noise_block_mad},
                  {"bias", {n.bias[0], n.bias[1], n.bias[2]}},
                  {"blocks_over", {{"k", n.k}, {"count", n.blocks_over}, {"share", n.share_over()}}}};
  } else if (v.compare) {
    j["graded_by"] = "pixels";
  }
  return j;
}

}  // namespace rt::api
