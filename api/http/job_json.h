#pragma once

#include <nlohmann/json.hpp>

#include "api/http/job_service.h"

namespace rt::api {

// RFC 3339 UTC with milliseconds, e.g. 2026-12-14T02:31:14.123Z.
[[nodiscard]] std::string rfc3339(Clock::time_point t);

// The job status body of API.md.
[[nodiscard]] nlohmann::json job_to_json(const JobStatus& s);

}  // namespace rt::api
