#include "api/http/problem_types.h"

#include <algorithm>

namespace rt::api {

std::span<const ProblemType> problem_types() {
  static constexpr ProblemType kTypes[] = {
      {"bad-request", 400, "Bad request",
       "A query parameter or the body is malformed; detail names which and what is accepted."},
      {"invalid-scene", 400, "The scene is not valid",
       "The scene does not decode. errors lists each mistake with its place: a line for text scenes, a JSON "
       "Pointer (path) for JSON scenes, neither for a command the whole scene lacks; warnings lists what lenient "
       "reading skipped."},
      {"unauthorized", 401, "Missing or wrong bearer token",
       "This server needs Authorization: Bearer <token> on every /v1/ request; the header was missing or the "
       "token did not match."},
      {"not-found", 404, "Not found", "No job, example or resource has this name."},
      {"method-not-allowed", 405, "Method not allowed",
       "The path exists but not with this method; the Allow header lists the methods it takes."},
      {"not-ready", 409, "The job has not succeeded",
       "The job's image or comparison was asked for while the job is queued, running, failed or cancelled; "
       "state says which. Poll the job or follow its events until it succeeds."},
      {"gone", 410, "The job's result is gone",
       "The job was deleted, or its result was evicted to stay within the server's result memory; submit the "
       "scene again."},
      {"too-large", 413, "Over a configured limit",
       "The body, an image or a scene count (pixels, objects, lights, ray depth) is over one of the server's "
       "limits; detail names the limit."},
      {"unsupported-media-type", 415, "Unsupported Content-Type",
       "Scenes are application/json or text/plain; reference images are image/png or image/x-portable-pixmap."},
      {"unprocessable", 422, "The request cannot be processed",
       "The request is well formed but cannot be done, e.g. a reference image of another size than the render."},
      {"queue-full", 429, "The render queue is full", "Retry after the number of seconds in Retry-After."},
      {"internal", 500, "Internal error", "The server failed; the detail says where. Please report it."},
      {"unavailable", 503, "Service unavailable",
       "The server is shutting down, too many event streams are open, or the job store is unreachable; retry "
       "after Retry-After (another instance may answer)."},
      {"cancelled", 0, "Cancelled",
       "The job was cancelled (by a DELETE request, or the server shut down before it ran); its status stays as "
       "it was at that moment."},
      {"render-time-limit", 0, "Render time limit",
       "The render ran longer than the server's per-job time limit and was stopped."},
  };
  return kTypes;
}

std::optional<ProblemType> find_problem_type(std::string_view slug) {
  const auto types = problem_types();
  const auto it = std::find_if(types.begin(), types.end(), [&](const ProblemType& t) { return t.slug == slug; });
  if (it == types.end()) return std::nullopt;
  return *it;
}

std::string problem_type_page(const ProblemType& t) {
  // Every field is a constant of the table above: nothing from a request is echoed.
  std::string status = t.status != 0 ? "HTTP " + std::to_string(t.status) : "in a job's error";
  std::string html = "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\"><title>";
  html += std::string(t.title) + "</title></head>\n<body>\n<h1>" + std::string(t.title) + "</h1>\n";
  html += "<p><code>/problems/" + std::string(t.slug) + "</code> &middot; " + status + "</p>\n";
  html += "<p>" + std::string(t.description) + "</p>\n";
  html += "<p>Every error of this API is an RFC 9457 problem (<code>application/problem+json</code>) with "
          "<code>type</code>, <code>title</code>, <code>status</code> and <code>detail</code>. The routes are in "
          "<a href=\"/v1/openapi.json\">/v1/openapi.json</a>.</p>\n</body></html>\n";
  return html;
}

}  // namespace rt::api
