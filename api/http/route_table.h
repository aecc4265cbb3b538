#pragma once
// Every route the server answers: the HTTP layer registers handlers from this
// table (and 405 for the other methods), the metrics label requests by it, and
// the OpenAPI document must list exactly these.

#include <array>
#include <string_view>

namespace rt::api {

struct RouteSpec {
  std::string_view name;      // metrics label and OpenAPI path template
  std::string_view pattern;   // httplib regex
  std::string_view methods;   // allowed methods, comma separated (HEAD implied by GET)
};

// Job ids: letters, digits, '_' and '-', at most 64.
#define RT_JOB_ID "([A-Za-z0-9_-]{1,64})"

inline constexpr std::array<RouteSpec, 29> kRoutes{{
    {"/healthz", "/healthz", "GET"},
    {"/readyz", "/readyz", "GET"},
    {"/metrics", "/metrics", "GET"},
    {"/v1/openapi.json", "/v1/openapi.json", "GET"},
    {"/v1/scene.schema.json", "/v1/scene.schema.json", "GET"},
    {"/v1/examples", "/v1/examples", "GET"},
    {"/v1/examples/{name}", "/v1/examples/([A-Za-z0-9_.-]{1,64})", "GET"},
    {"/v1/jobs", "/v1/jobs", "GET,POST"},
    {"/v1/jobs/{id}", "/v1/jobs/" RT_JOB_ID, "GET,DELETE"},
    {"/v1/jobs/{id}/image.png", "/v1/jobs/" RT_JOB_ID "/image\\.png", "GET"},
    {"/v1/jobs/{id}/image.ppm", "/v1/jobs/" RT_JOB_ID "/image\\.ppm", "GET"},
    {"/v1/jobs/{id}/image.pfm", "/v1/jobs/" RT_JOB_ID "/image\\.pfm", "GET"},
    {"/v1/jobs/{id}/image.f32", "/v1/jobs/" RT_JOB_ID "/image\\.f32", "GET"},
    {"/v1/jobs/{id}/image.var.pfm", "/v1/jobs/" RT_JOB_ID "/image\\.var\\.pfm", "GET"},
    {"/v1/jobs/{id}/thumb.png", "/v1/jobs/" RT_JOB_ID "/thumb\\.png", "GET"},
    {"/v1/jobs/{id}/events", "/v1/jobs/" RT_JOB_ID "/events", "GET"},
    {"/v1/jobs/{id}/compare", "/v1/jobs/" RT_JOB_ID "/compare", "POST"},
    {"/v1/jobs/{id}/diff.png", "/v1/jobs/" RT_JOB_ID "/diff\\.png", "GET"},
    {"/v1/jobs/{id}/flip.png", "/v1/jobs/" RT_JOB_ID "/flip\\.png", "GET"},
    {"/v1/jobs/{id}/preview.png", "/v1/jobs/" RT_JOB_ID "/preview\\.png", "GET"},
    {"/v1/render", "/v1/render", "POST"},
    {"/problems/{type}", "/problems/([a-z0-9-]{1,64})", "GET"},
    {"/v1/scenes/random", "/v1/scenes/random", "GET"},
    {"/v1/gradings", "/v1/gradings", "POST"},
    {"/v1/gradings/{id}", "/v1/gradings/" RT_JOB_ID, "GET"},
    {"/v1/gradings/{id}/events", "/v1/gradings/" RT_JOB_ID "/events", "GET"},
    {"/v1/gradings/{id}/cases/{index}/diff.png", "/v1/gradings/" RT_JOB_ID "/cases/([0-9]{1,4})/diff\\.png", "GET"},
    {"/v1/gradings/{id}/cases/{index}/flip.png", "/v1/gradings/" RT_JOB_ID "/cases/([0-9]{1,4})/flip\\.png", "GET"},
    {"/v1/gradings/{id}/cases/{index}/candidate.png", "/v1/gradings/" RT_JOB_ID "/cases/([0-9]{1,4})/candidate\\.png", "GET"},
}};

#undef RT_JOB_ID

}  // namespace rt::api
