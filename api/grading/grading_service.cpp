#include "api/grading/grading_service.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <random>

#include "api/codecs/base64.h"
#include "api/http/job_json.h"
#include "api/grading/random_scene.h"
#include "api/codecs/scene_codec.h"
#include "core/image/image_io.h"
#include "core/integrators/integrator_traits.h"
#include "core/sampling/rng.h"

namespace rt::api {

namespace {

enum class CaseState : std::uint8_t { pending, graded, failed, not_graded };

const char* case_state_name(CaseState s) {
  switch (s) {
    case CaseState::pending: return "pending";
    case CaseState::graded: return "graded";
    case CaseState::failed: return "failed";
    case CaseState::not_graded: return "not_graded";
  }
  return "pending";
}

Problem bad(std::string detail) { return Problem{ErrorKind::bad_request, std::move(detail), nlohmann::json::object()}; }

// One case of a grading.
struct GradingCase {
  nlohmann::json scene_info;              // where the scene came from
  std::optional<Image8> candidate;
  std::string candidate_png;              // the candidate as PNG, for side-by-side views
  std::optional<SubmitRequest> to_submit;  // decoded, not yet accepted (queue full)
  std::string job_id;
  CaseState state = CaseState::pending;
  std::string reason;                      // failed / not graded: why
  nlohmann::json errors;                   // a bad scene's issues
  std::optional<CaseVerdict> verdict;
  bool noisy = false;                      // Monte Carlo (traits): judged by the reference's noise
  Integrator integrator = Integrator::whitted;  // the scene's: the tone map of a noisy grading
};

// The problem with the grading document's top level, if any.
std::optional<Problem> check_document(const nlohmann::json& doc) {
  if (!doc.is_object()) return bad("the grading must be a JSON object with \"cases\"");
  for (const auto& [key, v] : doc.items()) {
    if (key != "cases" && key != "policy") return bad("/" + key + ": unknown key (cases, policy)");
  }
  const auto cases_it = doc.find("cases");
  if (cases_it == doc.end() || !cases_it->is_array() || cases_it->empty()) {
    return bad("/cases: must be a non-empty array");
  }
  if (cases_it->size() > GradingService::kMaxCases) {
    return Problem{ErrorKind::payload_too_large,
                   "/cases: at most " + std::to_string(GradingService::kMaxCases) + " cases a grading",
                   nlohmann::json::object()};
  }
  return std::nullopt;
}

// A case's scene as text, and where it came from.
struct CaseScene {
  std::string text;
  nlohmann::json info;
};

// The scene of case `c` (at JSON pointer `at`, index i): text or JSON
// (string or object), a generated one, or the part "scene<i>".
std::variant<CaseScene, Problem> case_scene(const nlohmann::json& c, const std::string& at, std::size_t i,
                                            const std::map<std::string, std::string>& parts) {
  const auto part_scene = parts.find("scene" + std::to_string(i));
  if (c.contains("random")) {
    const nlohmann::json& r = c["random"];
    if (!r.is_object() || !r.contains("homework") || !r["homework"].is_number_integer() ||
        !r.contains("seed") || !r["seed"].is_number_unsigned()) {
      return bad(at + "/random: must be {\"homework\": 1|2|3|5, \"seed\": non-negative integer}");
    }
    const auto hw = r["homework"].get<std::int64_t>();
    const auto seed = r["seed"].get<std::uint64_t>();
    const auto text = random_scene(static_cast<int>(std::clamp<std::int64_t>(hw, -1, 1000)), seed);
    if (!text) return bad(at + "/random/homework: must be 1, 2, 3 or 5");
    return CaseScene{*text,
                     {{"source", "random"}, {"homework", hw}, {"seed", seed},
                      {"generator_version", kRandomSceneVersion},
                      {"url", "/v1/scenes/random?homework=" + std::to_string(hw) + "&seed=" + std::to_string(seed)}}};
  }
  if (c.contains("scene")) {
    const nlohmann::json& s = c["scene"];
    if (s.is_string()) return CaseScene{s.get<std::string>(), {{"source", "inline"}}};
    if (s.is_object()) return CaseScene{s.dump(), {{"source", "inline"}}};
    return bad(at + "/scene: must be a scene (course text or JSON object)");
  }
  if (part_scene != parts.end()) return CaseScene{part_scene->second, {{"source", "part"}, {"part", part_scene->first}}};
  return bad(at + ": needs \"scene\" or \"random\" (or a part scene" + std::to_string(i) + ")");
}

// The candidate image's bytes of case `c`: base64 in JSON, or raw bytes in
// the part "image<i>"; nullopt when there is none. The problem when the
// base64 is not.
std::variant<std::optional<std::string>, Problem> case_image(const nlohmann::json& c, const std::string& at,
                                                             std::size_t i,
                                                             const std::map<std::string, std::string>& parts) {
  const auto part_image = parts.find("image" + std::to_string(i));
  if (c.contains("image")) {
    if (!c["image"].is_string()) return bad(at + "/image: must be a base64 PNG or PPM");
    std::optional<std::string> bytes = base64_decode(c["image"].get<std::string>());
    if (!bytes) return bad(at + "/image: is not valid base64");
    return bytes;
  }
  if (part_image != parts.end()) return std::optional<std::string>(part_image->second);
  return std::optional<std::string>();
}

// The case of a scene and a candidate image: from here on, what is wrong
// fails the case, not the grading. A case that can be graded gets the
// reference's job to submit.
GradingCase make_case(CaseScene scene, const std::optional<std::string>& image_bytes, const DecodeOptions& opt,
                      std::int64_t max_pixels) {
  GradingCase k;
  k.scene_info = std::move(scene.info);
  SceneDecode d = decode_scene(scene.text, sniff_encoding(scene.text), opt);
  if (!image_bytes) {
    k.state = CaseState::failed;
    k.reason = "no candidate image";
  } else {
    DecodeResult img = decode_image(*image_bytes, max_pixels);
    if (!img.image) {
      k.state = CaseState::failed;
      k.reason = "candidate image: " + img.error;
    } else {
      k.candidate_png = encode_png(*img.image);
      k.candidate = std::move(img.image);
    }
  }
  if (!d.ok()) {
    k.state = CaseState::failed;
    k.reason = "scene: " + (d.errors.empty() ? std::string("does not decode") : describe(d.errors.front()));
    k.errors = nlohmann::json::array();
    for (const auto& e : d.errors) k.errors.push_back(issue_to_json(e));
  } else if (traits(d.scene->integrator).noisy && d.scene->samples <= 1) {
    k.state = CaseState::not_graded;
    k.reason = "a path-traced scene of one sample a pixel has no noise estimate to grade by (SAMPLES 2 or more)";
  } else if (k.state == CaseState::pending) {
    k.noisy = traits(d.scene->integrator).noisy;
    k.integrator = d.scene->integrator;
    SubmitRequest req;
    req.key = scene_key(*d.scene, req.options);
    req.scene = std::move(*d.scene);
    req.warnings = std::move(d.warnings);
    k.to_submit = std::move(req);
  }
  return k;
}

// A grading id: unique within the process (by `counter`) and not guessable
// from the previous one.
std::string grading_id(std::uint64_t counter) {
  static thread_local std::mt19937_64 gen{std::random_device{}()};
  const std::uint64_t r = mix64(gen() ^ counter);
  static constexpr char kHex[] = "0123456789abcdef";
  std::string id = "g";
  for (int b = 0; b < 16; ++b) id += kHex[(r >> (b * 4)) & 15];
  return id;
}

}  // namespace

struct GradingService::Grading {
  using Case = GradingCase;
  std::mutex mutex;
  std::string id;
  GradingPolicy policy;
  std::vector<Case> cases;
  std::uint64_t version = 1;
  Clock::time_point created_at = Clock::now();
  std::optional<Clock::time_point> finished_at;
};

GradingService::GradingService(JobService& jobs, SceneLimits limits, std::int64_t max_image_pixels)
    : jobs_(jobs), limits_(limits), max_pixels_(max_image_pixels) {}

GradingService::~GradingService() = default;

std::variant<std::string, Problem> GradingService::create(const nlohmann::json& doc,
                                                          const std::map<std::string, std::string>& parts) {
  if (std::optional<Problem> p = check_document(doc)) return std::move(*p);
  PolicyParse pp = parse_policy(doc.value("policy", nlohmann::json()), "/policy");
  if (!pp.error.empty()) return bad(pp.error);

  const nlohmann::json& cases = doc.at("cases");
  auto g = std::make_shared<Grading>();
  g->policy = pp.policy;
  DecodeOptions opt;
  opt.limits = limits_;
  for (std::size_t i = 0; i < cases.size(); ++i) {
    const nlohmann::json& c = cases[i];
    const std::string at = "/cases/" + std::to_string(i);
    if (!c.is_object()) return bad(at + ": must be an object");
    for (const auto& [key, v] : c.items()) {
      if (key != "scene" && key != "random" && key != "image") return bad(at + "/" + key + ": unknown key (scene, random, image)");
    }
    std::variant<CaseScene, Problem> scene = case_scene(c, at, i, parts);
    if (Problem* p = std::get_if<Problem>(&scene)) return std::move(*p);
    std::variant<std::optional<std::string>, Problem> image = case_image(c, at, i, parts);
    if (Problem* p = std::get_if<Problem>(&image)) return std::move(*p);
    g->cases.push_back(make_case(std::get<CaseScene>(std::move(scene)), std::get<0>(image), opt, max_pixels_));
  }

  {
    std::lock_guard lock(mutex_);
    ++counter_;
    g->id = grading_id(counter_);
    gradings_[g->id] = g;
    order_.push_back(g->id);
    while (order_.size() > kMaxGradings) {
      gradings_.erase(order_.front());
      order_.erase(order_.begin());
    }
  }
  {
    std::lock_guard lock(g->mutex);
    advance(*g);
  }
  return g->id;
}

std::shared_ptr<GradingService::Grading> GradingService::find(const std::string& id) {
  std::lock_guard lock(mutex_);
  const auto it = gradings_.find(id);
  return it == gradings_.end() ? nullptr : it->second;
}

void GradingService::advance(Grading& g) {
  bool changed = false;
  for (Grading::Case& c : g.cases) {
    if (c.state != CaseState::pending) continue;
    if (c.to_submit) {
      SubmitResult r = jobs_.submit(*c.to_submit);
      if (r.outcome == SubmitOutcome::accepted && r.status) {
        c.job_id = r.status->id;
        c.to_submit.reset();
        changed = true;
      } else if (r.outcome == SubmitOutcome::shutting_down) {
        c.state = CaseState::failed;
        c.reason = "the server is shutting down; the reference was not rendered";
        c.to_submit.reset();
        changed = true;
        continue;
      } else {
        continue;  // queue full: try again on the next look
      }
    }
    const JobLookup l = jobs_.status(c.job_id);
    if (l.lookup != Lookup::found || !l.status) {
      c.state = CaseState::failed;
      c.reason = "the reference job " + c.job_id + " is gone";
      changed = true;
      continue;
    }
    if (!is_terminal(l.status->state)) continue;
    changed = true;
    if (l.status->state != JobState::succeeded) {
      c.state = CaseState::failed;
      c.reason = std::string("the reference render ") + to_string(l.status->state) +
                 (l.status->error ? ": " + l.status->error->detail : "");
      continue;
    }
    const JobLookup res = jobs_.result(c.job_id);
    if (res.lookup != Lookup::found || !res.result) {
      c.state = CaseState::failed;
      c.reason = "the reference image of job " + c.job_id + " is gone";
      continue;
    }
    const RenderResult& ref = *res.result;
    if (c.noisy) {
      if (ref.variance.rgb.size() != ref.hdr.rgb.size()) {
        c.state = CaseState::failed;
        c.reason = "the reference of job " + c.job_id + " has no variance image to grade by";
        continue;
      }
      c.verdict = grade_noisy(ref.ldr, ref.hdr, ref.variance, c.integrator, *c.candidate, g.policy);
    } else {
      c.verdict = grade_images(ref.ldr, *c.candidate, g.policy);
    }
    c.state = CaseState::graded;
    c.reason = c.verdict->reason;
    c.candidate.reset();  // judged: the PNG copy stays for the views
  }
  if (changed) {
    ++g.version;
    const bool done = std::none_of(g.cases.begin(), g.cases.end(),
                                   [](const Grading::Case& c) { return c.state == CaseState::pending; });
    if (done && !g.finished_at) g.finished_at = Clock::now();
  }
}

nlohmann::json GradingService::to_json(const Grading& g) const {
  const std::string base = "/v1/gradings/" + g.id;
  nlohmann::json cases = nlohmann::json::array();
  std::size_t done = 0, gradable = 0, passed = 0;
  std::optional<std::size_t> worst;
  // Worse = failed before passed, then the larger FLIP; a case failed with
  // no metrics (bad scene, wrong size, no image) is worst of all.
  auto badness = [](const Grading::Case& c) {
    const double fail = c.verdict && c.verdict->passed ? 0.0 : 1.0;
    const double f = c.verdict && c.verdict->compare ? c.verdict->flip_mean : 2.0;
    return std::array<double, 2>{fail, f};
  };
  for (std::size_t i = 0; i < g.cases.size(); ++i) {
    const Grading::Case& c = g.cases[i];
    nlohmann::json j = c.verdict ? verdict_to_json(*c.verdict, g.policy) : nlohmann::json::object();
    j["index"] = i;
    j["state"] = case_state_name(c.state);
    j["scene"] = c.scene_info;
    if (c.state == CaseState::pending) {
      j["passed"] = nullptr;
    } else if (c.state == CaseState::not_graded) {
      j["passed"] = nullptr;
      j["reason"] = c.reason;
    } else {
      j["passed"] = c.verdict ? c.verdict->passed : false;
      j["reason"] = c.reason;
    }
    if (!c.errors.is_null()) j["errors"] = c.errors;
    if (!c.job_id.empty()) {
      j["reference"] = "/v1/jobs/" + c.job_id;
      j["reference_image"] = "/v1/jobs/" + c.job_id + "/image.png";
    }
    if (!c.candidate_png.empty()) j["candidate"] = base + "/cases/" + std::to_string(i) + "/candidate.png";
    if (c.verdict && !c.verdict->diff_png.empty()) {
      j["diff"] = base + "/cases/" + std::to_string(i) + "/diff.png";
      j["flip_map"] = base + "/cases/" + std::to_string(i) + "/flip.png";
    }
    if (c.state != CaseState::pending) ++done;
    if (c.state == CaseState::graded || c.state == CaseState::failed) {
      ++gradable;
      if (c.verdict && c.verdict->passed) ++passed;
      if (!worst || badness(c) > badness(g.cases[*worst])) worst = i;
    }
    cases.push_back(std::move(j));
  }
  const bool finished = done == g.cases.size();
  nlohmann::json out = {{"id", g.id},
                        {"state", finished ? "succeeded" : done == 0 ? "queued" : "running"},
                        {"progress", double(done) / double(g.cases.size())},
                        {"created_at", rfc3339(g.created_at)},
                        {"policy", policy_to_json(g.policy)},
                        {"cases_total", g.cases.size()},
                        {"cases_done", done},
                        {"cases_passed", passed},
                        {"cases", std::move(cases)},
                        {"links", {{"self", base}, {"events", base + "/events"}}}};
  if (g.finished_at) out["finished_at"] = rfc3339(*g.finished_at);
  // passed / score are final only when every case is done; worst so far.
  out["passed"] = finished ? nlohmann::json(gradable == passed) : nlohmann::json(nullptr);
  out["score"] = finished && gradable > 0 ? nlohmann::json(double(passed) / double(gradable)) : nlohmann::json(nullptr);
  out["worst"] = worst ? nlohmann::json(*worst) : nlohmann::json(nullptr);
  return out;
}

std::optional<nlohmann::json> GradingService::report(const std::string& id) {
  auto g = find(id);
  if (!g) return std::nullopt;
  std::lock_guard lock(g->mutex);
  advance(*g);
  nlohmann::json j = to_json(*g);
  j["version"] = g->version;
  return j;
}

std::optional<std::uint64_t> GradingService::version(const std::string& id) {
  auto g = find(id);
  if (!g) return std::nullopt;
  std::lock_guard lock(g->mutex);
  return g->version;
}

std::optional<std::string> GradingService::artifact(const std::string& id, std::size_t index, Artifact kind) {
  auto g = find(id);
  if (!g) return std::nullopt;
  std::lock_guard lock(g->mutex);
  if (index >= g->cases.size()) return std::nullopt;
  const Grading::Case& c = g->cases[index];
  if (kind == Artifact::candidate) {
    if (c.candidate_png.empty()) return std::nullopt;
    return c.candidate_png;
  }
  if (!c.verdict) return std::nullopt;
  const std::string& png = kind == Artifact::diff ? c.verdict->diff_png : c.verdict->flip_png;
  if (png.empty()) return std::nullopt;
  return png;
}

}  // namespace rt::api
