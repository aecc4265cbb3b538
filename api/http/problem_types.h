#pragma once
// Every problem `type` the API writes ("/problems/<slug>", a URI reference
// relative to the server), with the short page GET on it answers, so that a
// type URI resolves to something that says what it means (RFC 9457 §3.1.1).

#include <optional>
#include <span>
#include <string>
#include <string_view>

namespace rt::api {

struct ProblemType {
  std::string_view slug;
  int status;  // the HTTP status it answers with; 0: only in a job's "error" (the job failed or was cancelled)
  std::string_view title;
  std::string_view description;  // what happened and what to do, one or two sentences
};

[[nodiscard]] std::span<const ProblemType> problem_types();
[[nodiscard]] std::optional<ProblemType> find_problem_type(std::string_view slug);

// A small self-contained HTML page describing the type.
[[nodiscard]] std::string problem_type_page(const ProblemType& type);

}  // namespace rt::api
