#include "api/http/http_api.h"

#include <httplib.h>

#include <algorithm>
#include <atomic>
#include <deque>
#include <map>
#include <thread>
#include <mutex>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <regex>
#include <string_view>
#include <tuple>
#include <variant>
#include <utility>
#include <vector>

#include "api/grading/grading_service.h"
#include "api/http/job_json.h"
#include "api/http/metric_text.h"
#include "api/http/openapi.h"
#include "api/http/problem.h"
#include "api/http/problem_types.h"
#include "api/grading/random_scene.h"
#include "api/http/route_table.h"
#include "api/codecs/scene_codec.h"
#include "core/metrics/flip.h"
#include "core/integrators/integrator_name.h"
#include "core/metrics/image_compare.h"
#include "core/image/image_io.h"
#include "core/image/image_thumbnail.h"

namespace rt::api {

namespace {

using httplib::Request;
using httplib::Response;
using Steady = std::chrono::steady_clock;

thread_local Steady::time_point t_request_start{};
thread_local bool t_body_over_limit = false;

constexpr std::string_view kMethods[] = {"GET", "POST", "PUT", "PATCH", "DELETE"};
constexpr int kThumbSide = 256;  // thumb.png: the longest side, pixels

std::string lower(std::string_view s) {
  std::string o(s);
  std::transform(o.begin(), o.end(), o.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  return o;
}

// The media type of a Content-Type header, without parameters, lower case.
std::string media_type(const Request& req) {
  std::string ct = req.get_header_value("Content-Type");
  if (auto p = ct.find(';'); p != std::string::npos) ct.resize(p);
  while (!ct.empty() && (ct.back() == ' ' || ct.back() == '\t')) ct.pop_back();
  return lower(ct);
}

bool constant_time_equal(std::string_view a, std::string_view b) {
  unsigned char diff = a.size() == b.size() ? 0 : 1;
  for (std::size_t i = 0; i < a.size(); ++i) diff |= static_cast<unsigned char>(a[i] ^ b[i % std::max<std::size_t>(1, b.size())]);
  return diff == 0;
}

std::optional<std::int64_t> parse_int(std::string_view s) {
  std::int64_t v = 0;
  const auto [p, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
  if (ec != std::errc() || p != s.data() + s.size()) return std::nullopt;
  return v;
}

// A yes/no query parameter, spelled any of the usual ways (case-insensitive).
constexpr std::string_view kFlagSpellings = "true/false, yes/no, on/off or 1/0";
std::optional<bool> parse_flag(std::string_view s) {
  const std::string v = lower(s);
  if (v == "true" || v == "yes" || v == "on" || v == "1") return true;
  if (v == "false" || v == "no" || v == "off" || v == "0") return false;
  return std::nullopt;
}

// A single byte range of a representation of `size` bytes (RFC 9110 §14.1.2):
// "bytes=a-b", "bytes=a-" or "bytes=-n". nullopt: no usable Range (absent,
// several ranges, another unit or malformed: the whole body is sent, which RFC
// 9110 allows); an empty range (first > last): unsatisfiable, 416.
struct ByteRange {
  std::size_t first = 0, last = 0;  // inclusive
  [[nodiscard]] bool satisfiable() const { return first <= last; }
};
std::optional<ByteRange> parse_byte_range(std::string_view h, std::size_t size) {
  constexpr std::string_view unit = "bytes=";
  if (h.substr(0, unit.size()) != unit) return std::nullopt;
  h.remove_prefix(unit.size());
  if (h.find(',') != std::string_view::npos) return std::nullopt;
  const std::size_t dash = h.find('-');
  if (dash == std::string_view::npos) return std::nullopt;
  auto num = [](std::string_view t) -> std::optional<std::size_t> {
    if (t.empty() || t.size() > 18) return std::nullopt;
    std::size_t v = 0;
    const auto [p, ec] = std::from_chars(t.data(), t.data() + t.size(), v);
    if (ec != std::errc() || p != t.data() + t.size()) return std::nullopt;
    return v;
  };
  const std::string_view a = h.substr(0, dash), b = h.substr(dash + 1);
  if (a.empty()) {  // the last n bytes
    const auto n = num(b);
    if (!n) return std::nullopt;
    if (*n == 0 || size == 0) return ByteRange{1, 0};
    return ByteRange{size - std::min(*n, size), size - 1};
  }
  const auto first = num(a);
  if (!first) return std::nullopt;
  std::size_t last = size == 0 ? 0 : size - 1;
  if (!b.empty()) {
    const auto l = num(b);
    if (!l || *l < *first) return std::nullopt;  // an invalid range is ignored, not refused
    last = std::min(*l, last);
  }
  if (*first >= size) return ByteRange{1, 0};
  return ByteRange{*first, last};
}

Problem problem(ErrorKind kind, std::string detail) { return Problem{kind, std::move(detail), nlohmann::json::object()}; }

void send_json(Response& res, int status, const nlohmann::json& j) {
  res.status = status;
  res.set_content(dump_json(j), "application/json");
}

// If-None-Match matches the strong ETag (weak comparison, as RFC 9110 asks for this header).
bool etag_matches(const Request& req, const std::string& etag) {
  const std::string inm = req.get_header_value("If-None-Match");
  if (inm.empty()) return false;
  std::size_t pos = 0;
  while (pos < inm.size()) {
    std::size_t end = inm.find(',', pos);
    if (end == std::string::npos) end = inm.size();
    std::string_view tag(inm.data() + pos, end - pos);
    while (!tag.empty() && tag.front() == ' ') tag.remove_prefix(1);
    while (!tag.empty() && tag.back() == ' ') tag.remove_suffix(1);
    if (tag.substr(0, 2) == "W/") tag.remove_prefix(2);
    if (tag == "*" || tag == etag) return true;
    pos = end + 1;
  }
  return false;
}

// Previews go to one event stream at most this often (issue 12).
constexpr std::chrono::milliseconds kPreviewInterval{500};

// The `preview` event: which pass the latest preview shows and where to get
// it. A partial preview (the tiles done so far of a pass still running)
// names the pass it belongs to and gets a URL of its own per preview, so
// that no cache serves an older one.
nlohmann::json preview_event(const std::string& id, const JobStatus& st) {
  const int pass = st.preview_partial ? st.pass + 1 : st.pass;
  std::string url = "/v1/jobs/" + id + "/preview.png?pass=" + std::to_string(pass);
  if (st.preview_partial) url += "&part=" + std::to_string(st.preview_seq);
  return {{"pass", pass},
          {"passes", st.passes},
          {"samples", st.preview_samples},
          {"partial", st.preview_partial},
          {"url", std::move(url)}};
}

std::string sse_event(std::string_view event, std::uint64_t id, const nlohmann::json& data) {
  return "id: " + std::to_string(id) + "\nevent: " + std::string(event) + "\ndata: " + dump_json(data) + "\n\n";
}

// Where an event stream is: the version last sent (to begin with the client's
// Last-Event-ID, 0 without one) and whether its last event has gone.
struct StreamCursor {
  std::uint64_t seen = 0;
  bool finished = false;
};

// The last event of a stream whose job or grading is gone (deleted, expired).
std::string gone_event(const std::string& id, StreamCursor& c) {
  c.finished = true;
  return sse_event("done", c.seen + 1, {{"id", id}, {"state", "gone"}});
}

// The scene encoding of a submission's Content-Type.
std::variant<SceneEncoding, Problem> scene_encoding(const Request& req) {
  const std::string mt = media_type(req);
  if (mt == "application/json") return SceneEncoding::json;
  if (mt == "text/plain") return SceneEncoding::text;
  if (mt == "model/gltf-binary" || mt == "model/gltf+json") return SceneEncoding::gltf;
  return problem(ErrorKind::unsupported_media_type,
                 "Content-Type must be application/json (JSON scene), text/plain (course text scene), "
                 "model/gltf-binary (GLB) or model/gltf+json (glTF with data: URIs), not '" +
                     mt.substr(0, 100) + "'");
}

// ?strict=: lenient or strict scene reading.
std::optional<Problem> parse_strict(const Request& req, DecodeOptions& opt) {
  if (!req.has_param("strict")) return std::nullopt;
  const auto v = parse_flag(req.get_param_value("strict"));
  if (!v) {
    return problem(ErrorKind::bad_request, std::string("strict must be ") + std::string(kFlagSpellings) + ", not '" +
                                               req.get_param_value("strict").substr(0, 40) + "'");
  }
  opt.strict = *v;
  return std::nullopt;
}

std::optional<Problem> parse_depth_limit_color(const Request& req, RenderOptions& ro) {
  if (!req.has_param("depth_limit_color")) return std::nullopt;
  const std::string v = req.get_param_value("depth_limit_color");
  if (v == "background") ro.depth_limit_color = DepthLimitColor::background;
  else if (v == "black") ro.depth_limit_color = DepthLimitColor::black;
  else return problem(ErrorKind::bad_request, "depth_limit_color must be background or black");
  return std::nullopt;
}

// ?samples=: overrides the scene's SAMPLES.
std::optional<Problem> parse_samples(const Request& req, const SceneLimits& limits, DecodeOptions& opt) {
  if (!req.has_param("samples")) return std::nullopt;
  const std::optional<std::int64_t> samples = parse_int(req.get_param_value("samples"));
  if (!samples || *samples < 1) return problem(ErrorKind::bad_request, "samples must be an integer of at least 1");
  if (*samples > limits.max_samples) {
    return problem(ErrorKind::payload_too_large, "samples " + std::to_string(*samples) + " exceeds the limit of " +
                                                     std::to_string(limits.max_samples));
  }
  opt.overrides.samples = static_cast<int>(*samples);
  return std::nullopt;
}

std::optional<Problem> parse_seed(const Request& req, RenderOptions& ro) {
  if (!req.has_param("seed")) return std::nullopt;
  const std::string v = req.get_param_value("seed");
  std::uint64_t seed = 0;
  const auto [p, ec] = std::from_chars(v.data(), v.data() + v.size(), seed);
  if (v.empty() || ec != std::errc() || p != v.data() + v.size()) {
    return problem(ErrorKind::bad_request, "seed must be an integer from 0 to 18446744073709551615");
  }
  ro.seed = seed;
  return std::nullopt;
}

// The image size and ray depth a glTF needs (the other encodings: overrides).
std::optional<Problem> parse_size_overrides(const Request& req, const SceneLimits& limits, DecodeOptions& opt) {
  for (const auto& [name, limit, slot] :
       {std::tuple{"width", limits.max_width, &opt.overrides.width},
        std::tuple{"height", limits.max_height, &opt.overrides.height},
        std::tuple{"ray_depth", limits.max_ray_depth, &opt.overrides.ray_depth}}) {
    if (!req.has_param(name)) continue;
    const auto v = parse_int(req.get_param_value(name));
    if (!v || *v < 1) return problem(ErrorKind::bad_request, std::string(name) + " must be an integer of at least 1");
    if (*v > limit) {
      return problem(ErrorKind::payload_too_large, std::string(name) + " " + std::to_string(*v) +
                                                       " exceeds the limit of " + std::to_string(limit));
    }
    *slot = static_cast<int>(*v);
  }
  return std::nullopt;
}

std::optional<Problem> parse_integrator(const Request& req, DecodeOptions& opt) {
  if (!req.has_param("integrator")) return std::nullopt;
  const auto integrator = integrator_from_name(req.get_param_value("integrator"));
  if (!integrator) return problem(ErrorKind::bad_request, "integrator must be whitted, flat or path");
  opt.overrides.integrator = *integrator;
  return std::nullopt;
}

// A submission's query parameters into the decode and render options, in
// this order; the problem with the first one that is wrong.
std::optional<Problem> parse_render_query(const Request& req, const SceneLimits& limits, DecodeOptions& opt,
                                          RenderOptions& ro) {
  if (auto p = parse_strict(req, opt)) return p;
  if (auto p = parse_depth_limit_color(req, ro)) return p;
  if (auto p = parse_samples(req, limits, opt)) return p;
  if (auto p = parse_seed(req, ro)) return p;
  if (auto p = parse_size_overrides(req, limits, opt)) return p;
  return parse_integrator(req, opt);
}

}  // namespace

void set_body_over_limit(bool over) { t_body_over_limit = over; }

struct HttpApi::Impl {
  httplib::Server& svr;
  JobService& jobs;
  ApiConfig cfg;
  HttpMetrics metrics;
  std::vector<std::regex> route_regex;
  std::atomic<int> streams{0};
  GradingService gradings;
  // FLIP maps of the last comparisons, newest last, at most kFlipMaps (this
  // process only: a map is a by-product of a compare answer, not a result).
  static constexpr std::size_t kFlipMaps = 32;
  std::mutex flip_mutex;
  std::deque<std::pair<std::string, std::string>> flip_maps;

  Impl(httplib::Server& s, JobService& j, ApiConfig c)
      : svr(s), jobs(j), cfg(std::move(c)), gradings(j, cfg.limits, cfg.max_compare_pixels) {
    for (const auto& r : kRoutes) route_regex.emplace_back(std::string(r.pattern));
  }

  std::string route_label(const std::string& path) const {
    for (std::size_t i = 0; i < kRoutes.size(); ++i) {
      if (std::regex_match(path, route_regex[i])) return std::string(kRoutes[i].name);
    }
    if (path.rfind("/v1/", 0) == 0) return "other";
    return "static";
  }

  void log(nlohmann::json record) const {
    if (cfg.log) cfg.log(record);
  }

  // Wraps a handler so that nothing it throws escapes into cpp-httplib.
  httplib::Server::Handler guard(std::function<void(const Request&, Response&)> fn) {
    return [fn = std::move(fn)](const Request& req, Response& res) {
      try {
        fn(req, res);
      } catch (const ServiceUnavailable& e) {
        res = Response{};
        write_problem(res, problem(ErrorKind::unavailable, e.what()));
        res.set_header("Retry-After", "1");
      } catch (const std::exception& e) {
        res = Response{};
        write_problem(res, problem(ErrorKind::internal, e.what()));
      } catch (...) {
        res = Response{};
        write_problem(res, problem(ErrorKind::internal, "unknown error"));
      }
    };
  }

  // The server's hooks, then the routes: each area its own step.
  void register_all() {
    install_request_checks();
    install_error_bodies();
    install_request_log();
    serve_web_files();
    register_routes();
    register_other_methods();
  }

  // Before routing: Range, NUL bytes in the path, the bearer token.
  void install_request_checks() {
    svr.set_pre_routing_handler([this](const Request& req, Response& res) {
      t_request_start = Steady::now();
      // cpp-httplib 0.11 applies Range to every answer, problem bodies
      // included (a 415 cut to 11 bytes of JSON), and to our explicit 200s
      // without making them 206; the image routes read the Range header
      // themselves (send_bytes). The Request is cpp-httplib's own non-const
      // object, so clearing its parsed ranges here is defined, and it is the
      // only hook before.
      if (!req.ranges.empty()) const_cast<Request&>(req).ranges.clear();
      // A decoded %00 cuts the name the static file handler opens:
      // "/index.html%00.txt" was index.html served as text/plain.
      if (req.path.find('\0') != std::string::npos) {
        write_problem(res, problem(ErrorKind::bad_request, "the path contains a NUL byte (%00)"));
        return httplib::Server::HandlerResponse::Handled;
      }
      if (!cfg.token.empty() && req.path.rfind("/v1/", 0) == 0) {
        const std::string auth = req.get_header_value("Authorization");
        const std::string_view prefix = "Bearer ";
        if (auth.size() <= prefix.size() || lower(auth.substr(0, prefix.size())) != "bearer " ||
            !constant_time_equal(std::string_view(auth).substr(prefix.size()), cfg.token)) {
          res.set_header("WWW-Authenticate", "Bearer realm=\"rt\"");
          write_problem(res, problem(ErrorKind::unauthorized, auth.empty() ? "this server needs Authorization: Bearer <token>"
                                                                            : "the bearer token is wrong"));
          return httplib::Server::HandlerResponse::Handled;
        }
      }
      return httplib::Server::HandlerResponse::Unhandled;
    });
  }

  void install_error_bodies() {
    // cpp-httplib calls this for every status >= 400, including the ones our
    // handlers answered: keep a body that is already there.
    svr.set_error_handler(httplib::Server::HandlerWithResponse([this](const Request& req, Response& res) {
      if (!res.body.empty() || res.content_length_ > 0) return httplib::Server::HandlerResponse::Unhandled;
      if (res.status == 400 && std::exchange(t_body_over_limit, false)) res.status = 413;
      ErrorKind kind = ErrorKind::bad_request;
      std::string detail = "the request could not be read";
      switch (res.status) {
        case 404: kind = ErrorKind::not_found; detail = "no resource at " + req.path.substr(0, 200); break;
        case 413: kind = ErrorKind::payload_too_large; detail = "the body exceeds the limit of " + std::to_string(cfg.max_body_bytes) + " bytes"; break;
        case 414: kind = ErrorKind::bad_request; detail = "the request URI is too long"; break;
        case 416: kind = ErrorKind::bad_request; detail = "the requested range cannot be satisfied"; break;
        case 500: kind = ErrorKind::internal; detail = "internal error"; break;
        case 503: kind = ErrorKind::unavailable; detail = "the service is unavailable"; break;
        default: break;
      }
      const int status = res.status;
      write_problem(res, problem(kind, detail));
      if (res.status != status && status >= 400) {
        // Keep cpp-httplib's status (e.g. 414, 416) with a problem body of the nearest kind.
        nlohmann::json body = problem(kind, detail).to_json();
        body["status"] = status;
        res.status = status;
        res.set_content(dump_json(body), "application/problem+json");
      }
      return httplib::Server::HandlerResponse::Handled;
    }));
  }

  // Metrics and one log record per request.
  void install_request_log() {
    svr.set_logger([this](const Request& req, const Response& res) {
      const std::string route = route_label(req.path);
      metrics.count(route, req.method, res.status);
      double ms = 0.0;
      if (t_request_start != Steady::time_point{}) {
        ms = std::chrono::duration<double, std::milli>(Steady::now() - t_request_start).count();
      }
      t_request_start = {};
      log({{"event", "request"}, {"method", req.method}, {"path", req.path.substr(0, 200)}, {"route", route},
           {"status", res.status}, {"ms", ms}, {"bytes", res.body.size() + res.content_length_},
           {"remote", req.remote_addr}});
    });
  }

  void serve_web_files() {
    if (!cfg.web_dir.empty()) {
      svr.set_mount_point("/", cfg.web_dir);
      svr.set_file_extension_and_mimetype_mapping("js", "text/javascript");
      svr.set_file_extension_and_mimetype_mapping("mjs", "text/javascript");
      svr.set_file_request_handler([](const Request&, Response& res) {
        res.set_header("X-Content-Type-Options", "nosniff");
        res.set_header("Content-Security-Policy",
                       "default-src 'self'; img-src 'self' blob: data:; style-src 'self' 'unsafe-inline'; connect-src 'self'");
        res.set_header("Cache-Control", "no-cache");
      });
    }
  }

  // A grading case's images, one handler each for the binding table below.
  void get_grading_diff(const Request& req, Response& res) {
    get_grading_image(req, res, GradingService::Artifact::diff);
  }
  void get_grading_flip_map(const Request& req, Response& res) {
    get_grading_image(req, res, GradingService::Artifact::flip_map);
  }
  void get_grading_candidate(const Request& req, Response& res) {
    get_grading_image(req, res, GradingService::Artifact::candidate);
  }

  // Every route of kRoutes with a handler, one row each.
  void register_routes() {
    using Fn = void (Impl::*)(const Request&, Response&);
    struct Binding {
      std::string_view route, method;
      Fn fn;
    };
    static constexpr Binding kBindings[] = {
        {"/healthz", "GET", &Impl::healthz},
        {"/readyz", "GET", &Impl::readyz},
        {"/metrics", "GET", &Impl::get_metrics},
        {"/v1/openapi.json", "GET", &Impl::get_openapi},
        {"/v1/scene.schema.json", "GET", &Impl::get_scene_schema},
        {"/v1/examples", "GET", &Impl::list_examples},
        {"/v1/examples/{name}", "GET", &Impl::get_example},
        {"/v1/jobs", "POST", &Impl::post_job},
        {"/v1/jobs", "GET", &Impl::list_jobs},
        {"/v1/jobs/{id}", "GET", &Impl::get_job},
        {"/v1/jobs/{id}", "DELETE", &Impl::delete_job},
        {"/v1/jobs/{id}/image.png", "GET", &Impl::get_png},
        {"/v1/jobs/{id}/image.ppm", "GET", &Impl::get_ppm},
        {"/v1/jobs/{id}/image.pfm", "GET", &Impl::get_pfm},
        {"/v1/jobs/{id}/image.f32", "GET", &Impl::get_f32},
        {"/v1/jobs/{id}/image.var.pfm", "GET", &Impl::get_variance},
        {"/v1/jobs/{id}/thumb.png", "GET", &Impl::get_thumb},
        {"/v1/jobs/{id}/events", "GET", &Impl::events},
        {"/v1/jobs/{id}/compare", "POST", &Impl::compare},
        {"/v1/jobs/{id}/diff.png", "GET", &Impl::get_diff},
        {"/v1/jobs/{id}/flip.png", "GET", &Impl::get_flip_map},
        {"/v1/jobs/{id}/preview.png", "GET", &Impl::get_preview},
        {"/v1/render", "POST", &Impl::post_render},
        {"/problems/{type}", "GET", &Impl::get_problem_type},
        {"/v1/scenes/random", "GET", &Impl::get_random_scene},
        {"/v1/gradings", "POST", &Impl::post_grading},
        {"/v1/gradings/{id}", "GET", &Impl::get_grading},
        {"/v1/gradings/{id}/events", "GET", &Impl::grading_events},
        {"/v1/gradings/{id}/cases/{index}/diff.png", "GET", &Impl::get_grading_diff},
        {"/v1/gradings/{id}/cases/{index}/flip.png", "GET", &Impl::get_grading_flip_map},
        {"/v1/gradings/{id}/cases/{index}/candidate.png", "GET", &Impl::get_grading_candidate},
    };
    for (const Binding& b : kBindings) {
      on(b.route, b.method, [this, fn = b.fn](const Request& req, Response& res) { (this->*fn)(req, res); });
    }
  }

  // A known path with a method it does not allow: 405 with Allow, as API.md asks
  // (cpp-httplib would answer 404); OPTIONS answers with Allow.
  void register_other_methods() {
    for (const auto& r : kRoutes) {
      const std::string allow = std::string(r.methods) + (r.methods.find("GET") != std::string_view::npos ? ",HEAD" : "") + ",OPTIONS";
      const std::string pattern(r.pattern);
      for (std::string_view m : kMethods) {
        if (r.methods.find(m) != std::string_view::npos) continue;
        auto h = [allow, m](const Request&, Response& res) {
          res.set_header("Allow", allow);
          write_problem(res, problem(ErrorKind::method_not_allowed, std::string(m) + " is not allowed here; allowed: " + allow));
        };
        if (m == "GET") svr.Get(pattern, h);
        else if (m == "POST") svr.Post(pattern, h);
        else if (m == "PUT") svr.Put(pattern, h);
        else if (m == "PATCH") svr.Patch(pattern, h);
        else if (m == "DELETE") svr.Delete(pattern, h);
      }
      svr.Options(pattern, [allow](const Request&, Response& res) {
        res.status = 204;
        res.set_header("Allow", allow);
      });
    }
  }

  void healthz(const Request&, Response& res) { send_json(res, 200, {{"status", "ok"}}); }

  void get_metrics(const Request&, Response& res) {
    std::string body = metrics.exposition(jobs.stats());
    gauge(body, "rt_event_streams", "Open event streams.", static_cast<std::uint64_t>(streams.load()));
    if (cfg.extra_metrics) body += cfg.extra_metrics();
    res.set_content(body, "text/plain; version=0.0.4; charset=utf-8");
  }

  void get_openapi(const Request&, Response& res) {
    res.set_content(dump_json(openapi_document()), "application/json");
  }

  void get_scene_schema(const Request&, Response& res) {
    res.set_content(dump_json(scene_json_schema()), "application/schema+json");
  }

  void get_png(const Request& req, Response& res) { get_image(req, res, ImageFormat::png); }
  void get_ppm(const Request& req, Response& res) { get_image(req, res, ImageFormat::ppm); }
  void get_pfm(const Request& req, Response& res) { get_image(req, res, ImageFormat::pfm); }
  void get_f32(const Request& req, Response& res) { get_image(req, res, ImageFormat::f32); }

  void on(std::string_view name, std::string_view method, std::function<void(const Request&, Response&)> fn) {
    const auto it = std::find_if(kRoutes.begin(), kRoutes.end(), [&](const RouteSpec& r) { return r.name == name; });
    if (it == kRoutes.end()) throw std::logic_error("route " + std::string(name) + " is not in kRoutes");
    const std::string pattern(it->pattern);
    auto h = guard(std::move(fn));
    if (method == "GET") svr.Get(pattern, h);
    else if (method == "POST") svr.Post(pattern, h);
    else if (method == "DELETE") svr.Delete(pattern, h);
  }

  void readyz(const Request&, Response& res) {
    if (jobs.draining()) return write_problem(res, problem(ErrorKind::unavailable, "the server is draining"));
    const QueueStats q = jobs.stats();
    if (q.queue_depth >= q.queue_capacity) {
      res.set_header("Retry-After", "1");
      return write_problem(res, problem(ErrorKind::unavailable, "the render queue is full"));
    }
    send_json(res, 200, {{"status", "ready"}, {"queue_depth", q.queue_depth}, {"queue_capacity", q.queue_capacity}});
  }

  struct Submission {
    std::optional<Problem> problem;
    SubmitRequest request;
    std::vector<SceneIssue> warnings;
  };

  Submission parse_submission(const Request& req) {
    Submission s;
    const std::variant<SceneEncoding, Problem> enc = scene_encoding(req);
    if (const Problem* p = std::get_if<Problem>(&enc)) {
      s.problem = *p;
      return s;
    }
    DecodeOptions opt;
    opt.limits = cfg.limits;
    RenderOptions ro;
    s.problem = parse_render_query(req, cfg.limits, opt, ro);
    if (s.problem) return s;
    SceneDecode d = decode_scene(req.body, std::get<SceneEncoding>(enc), opt);
    if (!d.ok()) {
      s.problem = scene_problem(d);
      return s;
    }
    s.request.key = scene_key(*d.scene, ro);
    s.request.scene = std::move(*d.scene);
    s.request.options = ro;
    s.request.warnings = std::move(d.warnings);
    return s;
  }

  // Submits; on refusal writes the problem and returns nullopt.
  std::optional<JobStatus> submit(const Request& req, Response& res) {
    if (jobs.draining()) {
      metrics.count_rejected("shutting_down");
      write_problem(res, problem(ErrorKind::unavailable, "the server is shutting down and accepts no new jobs"));
      return std::nullopt;
    }
    Submission s = parse_submission(req);
    if (s.problem) {
      metrics.count_rejected(s.problem->kind == ErrorKind::payload_too_large ? "too_large" : "invalid");
      write_problem(res, *s.problem);
      return std::nullopt;
    }
    SubmitResult r = jobs.submit(std::move(s.request));
    switch (r.outcome) {
      case SubmitOutcome::accepted: metrics.count_accepted(); return r.status;
      case SubmitOutcome::queue_full:
        metrics.count_rejected("queue_full");
        res.set_header("Retry-After", std::to_string(r.retry_after_s));
        write_problem(res, problem(ErrorKind::too_many_requests, "the render queue is full; retry after " +
                                                                     std::to_string(r.retry_after_s) + " s"));
        return std::nullopt;
      case SubmitOutcome::shutting_down:
        metrics.count_rejected("shutting_down");
        write_problem(res, problem(ErrorKind::unavailable, "the server is shutting down and accepts no new jobs"));
        return std::nullopt;
    }
    return std::nullopt;
  }

  void post_job(const Request& req, Response& res) {
    const auto st = submit(req, res);
    if (!st) return;
    res.set_header("Location", "/v1/jobs/" + st->id);
    send_json(res, 202, job_to_json(*st));
  }

  void list_jobs(const Request& req, Response& res) {
    std::size_t limit = 50;
    if (req.has_param("limit")) {
      const auto v = parse_int(req.get_param_value("limit"));
      if (!v || *v < 1 || *v > 1000) return write_problem(res, problem(ErrorKind::bad_request, "limit must be an integer from 1 to 1000"));
      limit = static_cast<std::size_t>(*v);
    }
    std::optional<JobState> state;
    if (req.has_param("state")) {
      state = job_state_from(req.get_param_value("state"));
      if (!state) return write_problem(res, problem(ErrorKind::bad_request, "state must be queued, running, succeeded, failed or cancelled"));
    }
    nlohmann::json arr = nlohmann::json::array();
    for (const auto& s : jobs.list(limit, state)) arr.push_back(job_to_json(s));
    send_json(res, 200, {{"jobs", std::move(arr)}});
  }

  // 404 / 410 for a lookup that found no live job; true when it wrote one.
  static bool missing(Response& res, Lookup l, const std::string& id) {
    if (l == Lookup::unknown) {
      write_problem(res, problem(ErrorKind::not_found, "no job " + id));
      return true;
    }
    if (l == Lookup::gone) {
      write_problem(res, problem(ErrorKind::gone, "job " + id + " was deleted or its result evicted"));
      return true;
    }
    return false;
  }

  void get_job(const Request& req, Response& res) {
    const std::string id = req.matches[1];
    const JobLookup l = jobs.status(id);
    if (missing(res, l.lookup, id)) return;
    send_json(res, 200, job_to_json(*l.status));
  }

  void delete_job(const Request& req, Response& res) {
    const std::string id = req.matches[1];
    const JobLookup l = jobs.cancel(id);
    if (missing(res, l.lookup, id)) return;
    send_json(res, 200, job_to_json(*l.status));
  }

  // The job's result, or the problem written (404, 410, 409 with state).
  std::shared_ptr<const RenderResult> result_or_problem(const std::string& id, Response& res, JobStatus* status) {
    JobLookup l = jobs.result(id);
    if (missing(res, l.lookup, id)) return nullptr;
    if (l.lookup == Lookup::not_ready) {
      Problem p = problem(ErrorKind::conflict, "job " + id + " is " + to_string(l.status->state) + ", not succeeded");
      p.extra["state"] = to_string(l.status->state);
      write_problem(res, p);
      return nullptr;
    }
    if (status != nullptr) *status = *l.status;
    return l.result;
  }

  void send_image(const Request& req, Response& res, const JobStatus& st, std::shared_ptr<const RenderResult> r,
                  ImageFormat f) {
    const std::string etag = "\"" + st.key.substr(0, 32) + "." + std::string(image_format_name(f)) + "\"";
    res.set_header("ETag", etag);
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Image-Width", std::to_string(r->hdr.width));
    res.set_header("X-Image-Height", std::to_string(r->hdr.height));
    res.set_header("X-Image-Channels", "3");
    res.set_header("Content-Disposition",
                   "inline; filename=\"" + st.id + "." + std::string(image_format_name(f)) + "\"");
    if (etag_matches(req, etag)) {
      res.status = 304;
      return;
    }
    std::shared_ptr<const std::string> bytes;
    if (f == ImageFormat::png) {
      bytes = std::shared_ptr<const std::string>(r, &r->png);  // aliases the retained result: no copy
    } else if (f == ImageFormat::ppm) {
      bytes = std::make_shared<const std::string>(encode_ppm(r->ldr));
    } else if (f == ImageFormat::pfm) {
      bytes = std::make_shared<const std::string>(encode_pfm(r->hdr));
    } else {
      bytes = std::make_shared<const std::string>(encode_f32(r->hdr));
    }
    send_bytes(req, res, etag, std::move(bytes), image_format_mime(f));
  }

  // 200 with the whole body, or 206 with one byte range of it (Range, unless
  // an If-Range names another version), or 416 for a range past the end.
  static void send_bytes(const Request& req, Response& res, const std::string& etag,
                         std::shared_ptr<const std::string> bytes, std::string_view mime) {
    res.set_header("Accept-Ranges", "bytes");
    const std::size_t size = bytes->size();
    std::size_t first = 0, count = size;
    res.status = 200;
    const std::string if_range = req.get_header_value("If-Range");
    if (req.has_header("Range") && (if_range.empty() || if_range == etag)) {
      if (const auto range = parse_byte_range(req.get_header_value("Range"), size)) {
        if (!range->satisfiable()) {
          res.set_header("Content-Range", "bytes */" + std::to_string(size));
          nlohmann::json body = problem(ErrorKind::bad_request, "the range is past the end of the " +
                                                                    std::to_string(size) + "-byte image")
                                    .to_json();
          body["status"] = 416;
          res.status = 416;
          res.set_content(dump_json(body), "application/problem+json");
          return;
        }
        first = range->first;
        count = range->last - range->first + 1;
        res.status = 206;
        res.set_header("Content-Range", "bytes " + std::to_string(range->first) + "-" + std::to_string(range->last) +
                                            "/" + std::to_string(size));
      }
    }
    res.set_content_provider(count, std::string(mime),
                             [bytes, first, count](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                               if (offset >= count) return true;
                               return sink.write(bytes->data() + first + offset, std::min(length, count - offset));
                             });
  }

  void get_thumb(const Request& req, Response& res) {
    const std::string id = req.matches[1];
    JobStatus st;
    auto r = result_or_problem(id, res, &st);
    if (!r) return;
    const std::string etag = "\"" + st.key.substr(0, 32) + ".thumb" + std::to_string(kThumbSide) + "\"";
    res.set_header("ETag", etag);
    res.set_header("Cache-Control", "no-cache");
    if (etag_matches(req, etag)) {
      res.status = 304;
      return;
    }
    const Image8 t = thumbnail(r->ldr, kThumbSide);
    res.set_header("X-Image-Width", std::to_string(t.width));
    res.set_header("X-Image-Height", std::to_string(t.height));
    res.set_header("X-Image-Channels", "3");
    send_bytes(req, res, etag, std::make_shared<const std::string>(encode_png(t)), "image/png");
  }

  void get_problem_type(const Request& req, Response& res) {
    const auto t = find_problem_type(req.matches[1].str());
    if (!t) return write_problem(res, problem(ErrorKind::not_found, "no problem type " + req.matches[1].str()));
    res.set_header("Cache-Control", "max-age=3600");
    res.set_content(problem_type_page(*t), "text/html; charset=utf-8");
  }

  void get_image(const Request& req, Response& res, ImageFormat f) {
    const std::string id = req.matches[1];
    JobStatus st;
    auto r = result_or_problem(id, res, &st);
    if (!r) return;
    send_image(req, res, st, std::move(r), f);
  }

  // The per-pixel variance of the mean (issue 13 item 4) as a 3-channel PFM:
  // 404 for a job of one sample a pixel, which has none (whatever its
  // state: it never will), else as the image routes (409 until it succeeded).
  void get_variance(const Request& req, Response& res) {
    const std::string id = req.matches[1];
    const JobLookup l = jobs.status(id);
    if (missing(res, l.lookup, id)) return;
    if (l.status->samples <= 1) {
      Problem p = problem(ErrorKind::not_found, "job " + id + " renders one sample a pixel, which has no variance "
                                                "estimate: ask for samples of 2 or more");
      p.extra["samples"] = l.status->samples;
      return write_problem(res, p);
    }
    JobStatus st;
    auto r = result_or_problem(id, res, &st);
    if (!r) return;
    if (r->variance.rgb.empty()) {
      return write_problem(res, problem(ErrorKind::not_found, "job " + id + " has no variance image"));
    }
    const std::string etag = "\"" + st.key.substr(0, 32) + ".var.pfm\"";
    res.set_header("ETag", etag);
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Image-Width", std::to_string(r->variance.width));
    res.set_header("X-Image-Height", std::to_string(r->variance.height));
    res.set_header("X-Image-Channels", "3");
    res.set_header("Content-Disposition", "inline; filename=\"" + st.id + ".var.pfm\"");
    if (etag_matches(req, etag)) {
      res.status = 304;
      return;
    }
    send_bytes(req, res, etag, std::make_shared<const std::string>(encode_pfm(r->variance)),
               image_format_mime(ImageFormat::pfm));
  }

  // Starts an event stream (a job's, a grading's): at most cfg.max_streams
  // open at once (503 with Retry-After past that), resumed after the client's
  // Last-Event-ID, kept out of caches and proxy buffers, a `retry` frame
  // first and a heartbeat comment after cfg.heartbeat without an event.
  // step(cursor, first, out) appends the events after cursor.seen to out
  // (after a short wait for them unless first: the provider is called again
  // at once), moves cursor.seen on and sets cursor.finished after the last.
  // step is called as const (the provider is a std::function): what it
  // changes between calls lives behind a shared_ptr it captures.
  template <class Step>
  void start_event_stream(const Request& req, Response& res, Step step) {
    if (streams.fetch_add(1) >= cfg.max_streams) {
      streams.fetch_sub(1);
      res.set_header("Retry-After", "2");
      return write_problem(res, problem(ErrorKind::unavailable, "too many open event streams (limit " +
                                                                    std::to_string(cfg.max_streams) + ")"));
    }
    struct Stream {
      StreamCursor cursor;
      bool started = false;
      Steady::time_point last_write = Steady::now();
    };
    auto s = std::make_shared<Stream>();
    if (const auto last = parse_int(req.get_header_value("Last-Event-ID")); last && *last > 0) {
      s->cursor.seen = static_cast<std::uint64_t>(*last);
    }
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Accel-Buffering", "no");
    res.set_chunked_content_provider(
        "text/event-stream",
        [this, s, step = std::move(step)](std::size_t, httplib::DataSink& sink) {
          if (s->cursor.finished) {
            sink.done();
            return true;
          }
          if (!sink.is_writable()) return false;
          std::string out;
          const bool first = !s->started;
          if (first) {
            s->started = true;
            out += "retry: 2000\n\n";
          }
          step(s->cursor, first, out);
          if (out.empty() && Steady::now() - s->last_write >= cfg.heartbeat) out = ": heartbeat\n\n";
          if (!out.empty()) {
            if (!sink.write(out.data(), out.size())) return false;
            s->last_write = Steady::now();
          }
          return true;
        },
        [this](bool) { streams.fetch_sub(1); });
  }

  void events(const Request& req, Response& res) {
    const std::string id = req.matches[1];
    const JobLookup l = jobs.status(id);
    if (missing(res, l.lookup, id)) return;
    struct Stream {
      std::optional<JobState> state;
      double progress = -1.0;
      // Previews: the newest one is sent at most every kPreviewInterval;
      // the ones that came in between are dropped, never queued.
      std::uint64_t preview_sent = 0;  // JobStatus::preview_seq last sent
      bool preview_pending = false;    // a newer one waits for the interval
      Steady::time_point last_preview{};
    };
    start_event_stream(
        req, res,
        [this, id, s = std::make_shared<Stream>()](StreamCursor& c, bool first, std::string& out) {
          JobLookup now;
          if (first) {
            now = jobs.status(id);
          } else {
            // Short waits keep the stream responsive to shutdown and disconnects.
            auto wait = std::min<std::chrono::milliseconds>(cfg.heartbeat, std::chrono::milliseconds(500));
            if (s->preview_pending) {  // wake when the held-back preview may go
              const auto due = std::chrono::duration_cast<std::chrono::milliseconds>(
                  s->last_preview + kPreviewInterval - Steady::now());
              wait = std::clamp(due, std::chrono::milliseconds(1), wait);
            }
            now = jobs.wait_for_change(id, c.seen, wait);
          }
          if (now.lookup != Lookup::found || !now.status) {
            out += gone_event(id, c);
          } else {
            const JobStatus& st = *now.status;
            // A preview goes before the state change that came with it
            // (a pass, or success) and before `done`.
            if (!s->state && st.version <= c.seen) s->preview_sent = std::max(s->preview_sent, st.preview_seq);  // resumed: seen it
            s->preview_pending = st.preview_seq > s->preview_sent &&
                                 (st.state == JobState::running || st.state == JobState::succeeded);
            if (s->preview_pending && Steady::now() - s->last_preview >= kPreviewInterval) {
              out += sse_event("preview", st.version, preview_event(id, st));
              s->preview_sent = st.preview_seq;
              s->preview_pending = false;
              s->last_preview = Steady::now();
            }
            if (st.version > c.seen) {
              if (!s->state || *s->state != st.state) {
                out += sse_event("state", st.version, job_to_json(st));
              } else if (st.progress != s->progress) {
                out += sse_event("progress", st.version,
                               {{"progress", st.progress}, {"state", to_string(st.state)}, {"rays", st.rays}});
              }
              s->state = st.state;
              s->progress = st.progress;
              c.seen = st.version;
              if (is_terminal(st.state)) {
                out += sse_event("done", st.version, job_to_json(st));
                c.finished = true;
              }
            } else if (!s->state) {
              s->state = st.state;  // resumed at the current version: nothing new to say
              s->progress = st.progress;
              if (is_terminal(st.state)) {
                out += sse_event("done", st.version, job_to_json(st));
                c.finished = true;
              }
            }
          }
        });
  }

  void compare(const Request& req, Response& res) {
    const std::string id = req.matches[1];
    int threshold = 8;
    if (req.has_param("threshold")) {
      const auto v = parse_int(req.get_param_value("threshold"));
      if (!v || *v < 0 || *v > 255) return write_problem(res, problem(ErrorKind::bad_request, "threshold must be an integer from 0 to 255"));
      threshold = static_cast<int>(*v);
    }
    JobStatus st;
    auto r = result_or_problem(id, res, &st);
    if (!r) return;
    const std::string mt = media_type(req);
    if (mt != "image/png" && mt != "image/x-portable-pixmap" && mt != "application/octet-stream" && !mt.empty()) {
      return write_problem(res, problem(ErrorKind::unsupported_media_type,
                                        "the reference must be image/png or image/x-portable-pixmap, not '" + mt.substr(0, 100) + "'"));
    }
    DecodeResult ref = decode_image(req.body, cfg.max_compare_pixels);
    if (!ref.image) {
      const bool too_big = ref.error.find("exceeds the limit") != std::string::npos;
      return write_problem(res, problem(too_big ? ErrorKind::payload_too_large : ErrorKind::bad_request,
                                        "reference image: " + ref.error));
    }
    if (ref.image->width != r->ldr.width || ref.image->height != r->ldr.height) {
      Problem p = problem(ErrorKind::unprocessable,
                          "the reference is " + std::to_string(ref.image->width) + "x" + std::to_string(ref.image->height) +
                              " but the render is " + std::to_string(r->ldr.width) + "x" + std::to_string(r->ldr.height));
      p.extra["reference_size"] = {ref.image->width, ref.image->height};
      p.extra["render_size"] = {r->ldr.width, r->ldr.height};
      return write_problem(res, p);
    }
    const CompareResult c = compare_images(r->ldr, *ref.image, threshold);
    jobs.set_diff(id, encode_png(diff_image(r->ldr, *ref.image, threshold)));
    // LDR-FLIP at the default 67 ppd, the uploaded image as the reference.
    const FlipResult f = flip(*ref.image, r->ldr);
    {
      std::string png = encode_png(flip_magma(f));
      std::lock_guard lock(flip_mutex);
      std::erase_if(flip_maps, [&](const auto& e) { return e.first == id; });
      flip_maps.emplace_back(id, std::move(png));
      if (flip_maps.size() > kFlipMaps) flip_maps.pop_front();
    }
    nlohmann::json j = {{"mean_abs_diff", c.mean_abs_diff},
                        {"flip", f.mean},
                        {"max_abs_diff", c.max_abs_diff},
                        {"rmse", c.rmse},
                        {"psnr_db", std::isfinite(c.psnr_db) ? nlohmann::json(c.psnr_db) : nlohmann::json(nullptr)},
                        {"exact_share", c.share_exact()},
                        {"width", r->ldr.width},
                        {"height", r->ldr.height},
                        {"pixels_over", {{"threshold", threshold}, {"count", c.pixels_over}, {"share", c.share_over()}}},
                        {"diff", "/v1/jobs/" + id + "/diff.png"},
                        {"flip_map", "/v1/jobs/" + id + "/flip.png"}};
    send_json(res, 200, j);
  }

  // The latest preview: 409 (with state) until the first one exists, as
  // image.png answers before success; the final image once it succeeded.
  void get_preview(const Request& req, Response& res) {
    const std::string id = req.matches[1];
    const JobLookup l = jobs.preview(id);
    if (missing(res, l.lookup, id)) return;
    if (l.lookup != Lookup::found || !l.preview || !l.preview->png) {
      const JobState state = l.status ? l.status->state : JobState::queued;
      Problem p = problem(ErrorKind::conflict, "job " + id + " is " + to_string(state) +
                                                   (state == JobState::queued || state == JobState::running
                                                        ? " and has no preview yet; one follows its first pass"
                                                        : "; it has no preview"));
      p.extra["state"] = to_string(state);
      return write_problem(res, p);
    }
    const Preview& pv = *l.preview;
    const std::string etag = "\"" + l.status->key.substr(0, 32) + ".preview." + std::to_string(pv.seq) + "\"";
    res.set_header("ETag", etag);
    res.set_header("Cache-Control", "no-cache");
    res.set_header("X-Preview-Pass", std::to_string(pv.pass));
    res.set_header("X-Preview-Passes", std::to_string(l.status->passes));
    res.set_header("X-Preview-Samples", std::to_string(pv.samples));
    res.set_header("X-Preview-Partial", pv.partial ? "true" : "false");
    if (etag_matches(req, etag)) {
      res.status = 304;
      return;
    }
    std::shared_ptr<const std::string> bytes = pv.png;
    res.status = 200;
    res.set_content_provider(bytes->size(), "image/png",
                             [bytes](std::size_t offset, std::size_t length, httplib::DataSink& sink) {
                               return sink.write(bytes->data() + offset, std::min(length, bytes->size() - offset));
                             });
  }

  void get_flip_map(const Request& req, Response& res) {
    const std::string id = req.matches[1];
    const JobLookup l = jobs.status(id);
    if (missing(res, l.lookup, id)) return;
    std::lock_guard lock(flip_mutex);
    const auto it = std::find_if(flip_maps.begin(), flip_maps.end(), [&](const auto& e) { return e.first == id; });
    if (it == flip_maps.end()) {
      return write_problem(res, problem(ErrorKind::not_found, "job " + id + " has no FLIP map here (not compared yet, or compared too long ago)"));
    }
    res.set_header("Cache-Control", "no-cache");
    res.set_content(it->second, "image/png");
  }

  void get_random_scene(const Request& req, Response& res) {
    const auto hw = parse_int(req.get_param_value("homework"));
    if (!hw || !random_scene_homework_supported(static_cast<int>(std::clamp<std::int64_t>(*hw, -1, 1000)))) {
      return write_problem(res, problem(ErrorKind::bad_request, "homework must be 1, 2, 3 or 5"));
    }
    std::uint64_t seed = 0;
    const std::string sv = req.get_param_value("seed");
    const auto [p, ec] = std::from_chars(sv.data(), sv.data() + sv.size(), seed);
    if (sv.empty() || ec != std::errc() || p != sv.data() + sv.size()) {
      return write_problem(res, problem(ErrorKind::bad_request, "seed must be an integer from 0 to 18446744073709551615"));
    }
    res.set_header("X-Scene-Generator-Version", std::to_string(kRandomSceneVersion));
    res.set_header("Cache-Control", "public, max-age=86400");
    res.set_content(*random_scene(static_cast<int>(*hw), seed), "text/plain; charset=utf-8");
  }

  void post_grading(const Request& req, Response& res) {
    const std::string mt = media_type(req);
    nlohmann::json doc;
    std::map<std::string, std::string> parts;
    if (mt == "application/json") {
      doc = nlohmann::json::parse(req.body, nullptr, false);
      if (doc.is_discarded()) return write_problem(res, problem(ErrorKind::bad_request, "the body is not valid JSON"));
    } else if (mt == "multipart/form-data") {
      // Parts: "grading" (the JSON document, images optional), "policy"
      // (JSON), "scene<N>" and "image<N>" (case N's scene and candidate).
      std::size_t cases = 0;
      nlohmann::json policy;
      for (const auto& [name, file] : req.files) {
        if (name == "grading" || name == "policy") {
          nlohmann::json j = nlohmann::json::parse(file.content, nullptr, false);
          if (j.is_discarded()) return write_problem(res, problem(ErrorKind::bad_request, "part '" + name + "' is not valid JSON"));
          (name == "grading" ? doc : policy) = std::move(j);
          continue;
        }
        const bool scene = name.rfind("scene", 0) == 0, image = name.rfind("image", 0) == 0;
        const auto n = (scene || image) ? parse_int(std::string_view(name).substr(5)) : std::nullopt;
        if (!n || *n < 0 || *n >= static_cast<std::int64_t>(GradingService::kMaxCases)) {
          return write_problem(res, problem(ErrorKind::bad_request,
                                            "unknown part '" + name.substr(0, 64) + "' (grading, policy, scene<N>, image<N>; N below " +
                                                std::to_string(GradingService::kMaxCases) + ")"));
        }
        cases = std::max(cases, static_cast<std::size_t>(*n) + 1);
        parts[name] = file.content;
      }
      if (doc.is_null()) {
        doc = {{"cases", nlohmann::json::array()}};
        for (std::size_t i = 0; i < cases; ++i) doc["cases"].push_back(nlohmann::json::object());
      }
      if (!policy.is_null() && doc.is_object()) doc["policy"] = std::move(policy);
    } else {
      return write_problem(res, problem(ErrorKind::unsupported_media_type,
                                        "a grading is application/json or multipart/form-data, not '" + mt.substr(0, 100) + "'"));
    }
    auto created = gradings.create(doc, parts);
    if (auto* p = std::get_if<Problem>(&created)) return write_problem(res, *p);
    const std::string id = std::get<std::string>(created);
    res.set_header("Location", "/v1/gradings/" + id);
    send_json(res, 202, *gradings.report(id));
  }

  void get_grading(const Request& req, Response& res) {
    const std::string id = req.matches[1];
    auto r = gradings.report(id);
    if (!r) return write_problem(res, problem(ErrorKind::not_found, "no grading " + id));
    res.set_header("Cache-Control", "no-cache");
    send_json(res, 200, *r);
  }

  void get_grading_image(const Request& req, Response& res, GradingService::Artifact kind) {
    const std::string id = req.matches[1];
    const auto index = parse_int(std::string(req.matches[2]));
    if (!gradings.version(id)) return write_problem(res, problem(ErrorKind::not_found, "no grading " + id));
    auto png = index ? gradings.artifact(id, static_cast<std::size_t>(*index), kind) : std::nullopt;
    if (!png) {
      return write_problem(res, problem(ErrorKind::not_found, "grading " + id + " has no such image for case " +
                                                                  std::string(req.matches[2]) + " (yet)"));
    }
    res.set_header("Cache-Control", "no-cache");
    res.set_content(std::move(*png), "image/png");
  }

  // Events: "progress" (the report, whenever a case finishes), "done" (the
  // final report) and heartbeats, like a job's; ids are the grading's versions.
  void grading_events(const Request& req, Response& res) {
    const std::string id = req.matches[1];
    if (!gradings.version(id)) return write_problem(res, problem(ErrorKind::not_found, "no grading " + id));
    start_event_stream(req, res, [this, id](StreamCursor& c, bool first, std::string& out) {
      // Gradings advance when looked at: look a few times a second.
      if (!first) std::this_thread::sleep_for(std::chrono::milliseconds(100));
      const auto r = gradings.report(id);
      if (!r) {
        out += gone_event(id, c);
        return;
      }
      const auto v = (*r)["version"].get<std::uint64_t>();
      if ((*r)["state"] == "succeeded") {
        out += sse_event("done", v, *r);
        c.finished = true;
      } else if (v > c.seen) {
        out += sse_event("progress", v, *r);
      }
      c.seen = std::max(c.seen, v);
    });
  }

  void get_diff(const Request& req, Response& res) {
    const std::string id = req.matches[1];
    const JobLookup l = jobs.status(id);
    if (missing(res, l.lookup, id)) return;
    auto png = jobs.diff(id);
    if (!png) return write_problem(res, problem(ErrorKind::not_found, "job " + id + " has not been compared yet"));
    res.set_header("Cache-Control", "no-cache");
    res.set_content(std::move(*png), "image/png");
  }

  void post_render(const Request& req, Response& res) {
    std::optional<ImageFormat> fmt = ImageFormat::png;
    if (req.has_param("format")) {
      fmt = image_format_from_name(req.get_param_value("format"));
      if (!fmt) return write_problem(res, problem(ErrorKind::bad_request, "format must be png, ppm, pfm or f32"));
    }
    auto timeout = cfg.sync_timeout;
    if (req.has_param("timeout_ms")) {
      const auto v = parse_int(req.get_param_value("timeout_ms"));
      if (!v || *v < 0 || *v > cfg.max_sync_timeout.count()) {
        return write_problem(res, problem(ErrorKind::bad_request, "timeout_ms must be an integer from 0 to " +
                                                                      std::to_string(cfg.max_sync_timeout.count())));
      }
      timeout = std::chrono::milliseconds(*v);
    }
    auto st = submit(req, res);
    if (!st) return;
    const std::string id = st->id;
    const auto deadline = Steady::now() + timeout;
    while (!is_terminal(st->state)) {
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Steady::now());
      if (left.count() <= 0) break;
      const JobLookup l = jobs.wait_for_change(id, st->version, left);
      if (l.lookup != Lookup::found || !l.status) break;
      st = l.status;
    }
    res.set_header("X-Job-Id", id);
    res.set_header("Location", "/v1/jobs/" + id);
    if (st->state == JobState::succeeded) {
      JobStatus final_status;
      auto r = result_or_problem(id, res, &final_status);
      if (r) send_image(req, res, final_status, std::move(r), *fmt);
      return;
    }
    if (st->state == JobState::failed) {
      Problem p = problem(ErrorKind::internal, st->error ? st->error->detail : "the render failed");
      p.extra["job"] = job_to_json(*st);
      return write_problem(res, p);
    }
    if (st->state == JobState::cancelled) {
      Problem p = problem(ErrorKind::unavailable, "the render was cancelled");
      p.extra["job"] = job_to_json(*st);
      res.set_header("Retry-After", "1");
      return write_problem(res, p);
    }
    // Not finished in time: the job goes on. 202 with Location, as POST
    // /v1/jobs answers, not a 503 that reads like a shutdown.
    res.set_header("Retry-After", "1");
    send_json(res, 202, job_to_json(*st));
  }

  void list_examples(const Request&, Response& res) {
    nlohmann::json arr = nlohmann::json::array();
    std::vector<std::string> names;
    std::error_code ec;
    if (!cfg.examples_dir.empty()) {
      for (const auto& e : std::filesystem::directory_iterator(cfg.examples_dir, ec)) {
        const std::string n = e.path().filename().string();
        const std::string ext = e.path().extension().string();
        if (e.is_regular_file(ec) && (ext == ".txt" || ext == ".json" || ext == ".gltf") && n[0] != '.') names.push_back(n);
      }
    }
    std::sort(names.begin(), names.end());
    for (const auto& n : names) {
      const std::string ext = std::filesystem::path(n).extension().string();
      arr.push_back({{"name", n},
                     {"encoding", ext == ".json" ? "json" : ext == ".gltf" ? "gltf" : "text"},
                     {"url", "/v1/examples/" + n}});
    }
    send_json(res, 200, {{"examples", std::move(arr)}});
  }

  void get_example(const Request& req, Response& res) {
    const std::string name = req.matches[1];
    const bool json = name.size() > 5 && name.substr(name.size() - 5) == ".json";
    const bool text = name.size() > 4 && name.substr(name.size() - 4) == ".txt";
    const bool gltf = name.size() > 5 && name.substr(name.size() - 5) == ".gltf";  // with data: URIs
    if (cfg.examples_dir.empty() || name[0] == '.' || (!json && !text && !gltf)) {
      return write_problem(res, problem(ErrorKind::not_found, "no example " + name));
    }
    std::ifstream in(std::filesystem::path(cfg.examples_dir) / name, std::ios::binary);
    if (!in) return write_problem(res, problem(ErrorKind::not_found, "no example " + name));
    std::string body((std::istreambuf_iterator<char>(in)), {});
    res.set_content(std::move(body), json ? "application/json" : gltf ? "model/gltf+json" : "text/plain; charset=utf-8");
  }
};

HttpApi::HttpApi(httplib::Server& server, JobService& jobs, ApiConfig config)
    : impl_(std::make_unique<Impl>(server, jobs, std::move(config))) {
  impl_->register_all();
}

HttpApi::~HttpApi() = default;

HttpMetrics& HttpApi::metrics() { return impl_->metrics; }

}  // namespace rt::api
