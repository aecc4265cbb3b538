// docs/API.md against the OpenAPI document the server serves: every path and
// method of the document has a "### `METHOD /path`" section in the guide, and
// every such section is a route of the document, so the two cannot drift.

#include <fstream>
#include <iterator>
#include <regex>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "api/http/openapi.h"

namespace {

using Route = std::pair<std::string, std::string>;  // method (upper case), path template

std::string text_of(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

std::string describe(const std::set<Route>& routes) {
  std::string s;
  for (const auto& [m, p] : routes) s += "  " + m + " " + p + "\n";
  return s;
}

TEST(ApiGuide, EveryRouteOfTheOpenApiDocumentHasASectionAndNoOther) {
  const std::string guide = text_of(RT_API_GUIDE);
  ASSERT_FALSE(guide.empty()) << "cannot read " << RT_API_GUIDE;

  std::set<Route> documented;
  const std::regex heading(R"(^### `(GET|POST|PUT|PATCH|DELETE) (/[^`\s]*)`\s*$)");
  std::size_t pos = 0;
  while (pos < guide.size()) {
    std::size_t nl = guide.find('\n', pos);
    if (nl == std::string::npos) nl = guide.size();
    const std::string line = guide.substr(pos, nl - pos);
    std::smatch m;
    if (std::regex_match(line, m, heading)) {
      EXPECT_TRUE(documented.emplace(m[1], m[2]).second) << "two sections for " << line;
    }
    pos = nl + 1;
  }

  std::set<Route> served;
  for (const auto& [path, item] : rt::api::openapi_document().at("paths").items()) {
    for (const auto& [method, op] : item.items()) {
      std::string upper = method;
      for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
      if (upper == "GET" || upper == "POST" || upper == "PUT" || upper == "PATCH" || upper == "DELETE") {
        served.emplace(upper, path);
      }
    }
  }
  ASSERT_FALSE(served.empty());

  std::set<Route> undocumented, unknown;
  for (const auto& r : served) {
    if (!documented.count(r)) undocumented.insert(r);
  }
  for (const auto& r : documented) {
    if (!served.count(r)) unknown.insert(r);
  }
  EXPECT_TRUE(undocumented.empty()) << "routes of /v1/openapi.json with no \"### `METHOD /path`\" section in "
                                       "docs/API.md:\n"
                                    << describe(undocumented);
  EXPECT_TRUE(unknown.empty()) << "sections of docs/API.md that are not routes of /v1/openapi.json:\n"
                               << describe(unknown);
}

}  // namespace
