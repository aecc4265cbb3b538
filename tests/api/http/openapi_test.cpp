// The OpenAPI document against the route table, and the scene JSON Schema
// against the JSON scene decoder. JSON Schema validation proper (a real
// validator, every scene file, mutations) is validate_openapi.py's part.

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <regex>
#include <set>
#include <tuple>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "api/http/openapi.h"
#include "api/http/route_table.h"
#include "api/codecs/scene_json.h"
#include "api/codecs/scene_text.h"
#include "core/integrators/integrator_traits.h"

#ifdef RT_HAVE_RT_API
#include "api/http/job_json.h"
#include "api/http/problem.h"
#endif

namespace {

using nlohmann::json;
using rt::api::openapi_document;
using rt::api::scene_json_schema;

const std::set<std::string> kHttpMethods = {"get", "put", "post", "delete", "options", "head", "patch", "trace"};
// Routes open without the bearer token (API.md: /healthz, /readyz; /metrics and the frontend too).
const std::set<std::string> kOpenPaths = {"/", "/healthz", "/readyz", "/metrics", "/problems/{type}"};

std::string lower(std::string_view s) {
  std::string o(s);
  for (char& c : o) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return o;
}

std::string read_text(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), {}};
}

// Follows a local "$ref" (only "#/..." refs are allowed in these documents).
const json& deref(const json& root, const json& node) {
  const json* n = &node;
  for (int hops = 0; n->is_object() && n->contains("$ref") && hops < 16; ++hops) {
    const std::string ref = (*n)["$ref"].get<std::string>();
    n = &root.at(json::json_pointer(ref.substr(1)));
  }
  return *n;
}

// The first schema on the $ref chain from `node` that has `member` (the last one if none has).
const json& with_member(const json& root, const json& node, const char* member) {
  const json* n = &node;
  for (int hops = 0; !n->contains(member) && n->contains("$ref") && hops < 16; ++hops) {
    n = &root.at(json::json_pointer((*n)["$ref"].get<std::string>().substr(1)));
  }
  return *n;
}

// Every (location, ref) of "$ref" members in `j`.
void collect_refs(const json& j, const std::string& at, std::vector<std::pair<std::string, std::string>>& out) {
  if (j.is_object()) {
    for (const auto& [k, v] : j.items()) {
      if (k == "$ref" && v.is_string()) out.emplace_back(at, v.get<std::string>());
      else collect_refs(v, at + "/" + k, out);
    }
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) collect_refs(j[i], at + "/" + std::to_string(i), out);
  }
}

void expect_refs_resolve(const json& doc, const char* name) {
  std::vector<std::pair<std::string, std::string>> refs;
  collect_refs(doc, "", refs);
  EXPECT_FALSE(refs.empty()) << name;
  for (const auto& [at, ref] : refs) {
    ASSERT_FALSE(ref.empty()) << name << " " << at;
    EXPECT_EQ(ref[0], '#') << name << " " << at << ": $ref " << ref << " leaves the document";
    if (ref[0] != '#') continue;
    bool found = false;
    try {
      found = doc.contains(json::json_pointer(ref.substr(1)));
    } catch (const json::exception& e) {
      ADD_FAILURE() << name << " " << at << ": $ref " << ref << " is not a JSON Pointer: " << e.what();
      continue;
    }
    EXPECT_TRUE(found) << name << " " << at << ": $ref " << ref << " does not resolve";
  }
}

// Every operation of the document: (path, method, operation).
std::vector<std::tuple<std::string, std::string, const json*>> operations() {
  std::vector<std::tuple<std::string, std::string, const json*>> out;
  for (const auto& [path, item] : openapi_document().at("paths").items()) {
    for (const auto& [method, op] : item.items()) {
      if (kHttpMethods.count(method)) out.emplace_back(path, method, &op);
    }
  }
  return out;
}

TEST(OpenApi, IsOpenApi31WithInfo) {
  const json& doc = openapi_document();
  EXPECT_TRUE(std::regex_match(doc.at("openapi").get<std::string>(), std::regex(R"(3\.1\.\d+)")));
  EXPECT_FALSE(doc.at("info").at("title").get<std::string>().empty());
  EXPECT_FALSE(doc.at("info").at("version").get<std::string>().empty());
}

TEST(OpenApi, SceneRequestExamplesDecode) {
  const json& content = openapi_document().at("components").at("requestBodies").at("Scene").at("content");
  int n = 0;
  for (const auto& [name, example] : content.at("application/json").at("examples").items()) {
    const rt::api::SceneDecode d = rt::api::decode_json_scene(example.at("value").dump());
    EXPECT_TRUE(d.ok()) << name;
    ++n;
  }
  EXPECT_GT(n, 0);
  const rt::api::SceneDecode t = rt::api::decode_text_scene(content.at("text/plain").at("example").get<std::string>());
  EXPECT_TRUE(t.ok());
}

TEST(OpenApi, PathsAndMethodsAreExactlyTheRouteTable) {
  std::set<std::pair<std::string, std::string>> expected = {{"/", "get"}};
  for (const auto& r : rt::api::kRoutes) {
    std::string_view methods = r.methods;
    while (!methods.empty()) {
      const auto comma = methods.find(',');
      expected.emplace(std::string(r.name), lower(methods.substr(0, comma)));
      methods = comma == std::string_view::npos ? std::string_view{} : methods.substr(comma + 1);
    }
  }
  std::set<std::pair<std::string, std::string>> documented;
  for (const auto& [path, method, op] : operations()) documented.emplace(path, method);
  for (const auto& e : expected) EXPECT_TRUE(documented.count(e)) << "not documented: " << e.second << " " << e.first;
  for (const auto& d : documented) EXPECT_TRUE(expected.count(d)) << "not a route: " << d.second << " " << d.first;
  // No path item without an operation.
  std::set<std::string> paths;
  for (const auto& e : expected) paths.insert(e.first);
  for (const auto& [path, item] : openapi_document().at("paths").items()) EXPECT_TRUE(paths.count(path)) << path;
}

TEST(OpenApi, EveryRefResolves) {
  expect_refs_resolve(openapi_document(), "openapi.json");
  expect_refs_resolve(scene_json_schema(), "scene.schema.json");
}

TEST(OpenApi, PathTemplatesHaveRequiredPathParameters) {
  const json& doc = openapi_document();
  const std::regex var(R"(\{([^}]+)\})");
  for (const auto& [path, method, op] : operations()) {
    std::set<std::string> in_template;
    for (std::sregex_iterator it(path.begin(), path.end(), var), end; it != end; ++it) in_template.insert((*it)[1]);
    std::set<std::string> declared;
    std::set<std::pair<std::string, std::string>> seen;
    const json& item = doc["paths"][path];
    for (const json* params : {item.contains("parameters") ? &item["parameters"] : nullptr,
                               op->contains("parameters") ? &(*op)["parameters"] : nullptr}) {
      if (params == nullptr) continue;
      for (const json& p : *params) {
        const json& param = deref(doc, p);
        const std::string name = param.at("name");
        const std::string in = param.at("in");
        EXPECT_TRUE(param.contains("schema")) << path << " " << name;
        if (in == "path") {
          declared.insert(name);
          EXPECT_EQ(param.value("required", false), true) << path << ": path parameter " << name;
        }
        // An operation's parameter may override the path item's; within one list no duplicates.
        if ((item.contains("parameters") && params == &item.at("parameters")) || !op->contains("parameters")) continue;
        EXPECT_TRUE(seen.emplace(name, in).second) << path << " " << method << ": duplicate " << name;
      }
    }
    EXPECT_EQ(in_template, declared) << method << " " << path;
  }
}

TEST(OpenApi, OperationIdsAreUniqueAndEveryOperationSucceedsSomehow) {
  std::set<std::string> ids;
  for (const auto& [path, method, op] : operations()) {
    ASSERT_TRUE(op->contains("operationId")) << method << " " << path;
    EXPECT_TRUE(ids.insert((*op)["operationId"].get<std::string>()).second) << (*op)["operationId"];
    bool success = false;
    for (const auto& [code, r] : op->at("responses").items()) success = success || code[0] == '2';
    EXPECT_TRUE(success) << method << " " << path << " has no 2xx response";
  }
}

TEST(OpenApi, EveryErrorIsAProblemAndEveryPathAnswers405) {
  const json& doc = openapi_document();
  const std::string problem_ref = "#/components/schemas/Problem";
  // A schema is a problem when it is Problem, or all of Problem and more, by $ref or not.
  std::function<bool(const json&)> is_problem = [&](const json& s) {
    if (s.value("$ref", "") == problem_ref) return true;
    if (s.contains("$ref")) return is_problem(deref(doc, s));
    if (!s.contains("allOf")) return false;
    return std::any_of(s["allOf"].begin(), s["allOf"].end(), is_problem);
  };
  for (const auto& [path, method, op] : operations()) {
    const json& responses = op->at("responses");
    for (const auto& [code, r] : responses.items()) {
      if (code[0] != '4' && code[0] != '5') continue;
      const json& resp = deref(doc, r);
      ASSERT_TRUE(resp.contains("content")) << method << " " << path << " " << code;
      const json& content = resp["content"];
      EXPECT_EQ(content.size(), 1u) << method << " " << path << " " << code;
      ASSERT_TRUE(content.contains("application/problem+json")) << method << " " << path << " " << code;
      EXPECT_TRUE(is_problem(content["application/problem+json"].at("schema"))) << method << " " << path << " " << code;
    }
    ASSERT_TRUE(responses.contains("405")) << method << " " << path;
    EXPECT_TRUE(deref(doc, responses["405"]).at("headers").contains("Allow")) << method << " " << path;
  }
}

TEST(OpenApi, BearerTokenGuardsExactlyTheV1Routes) {
  const json& doc = openapi_document();
  const json& scheme = doc.at("components").at("securitySchemes").at("bearer");
  EXPECT_EQ(scheme.at("type"), "http");
  EXPECT_EQ(scheme.at("scheme"), "bearer");
  EXPECT_EQ(doc.at("security"), json::parse(R"([{"bearer": []}])"));
  for (const auto& [path, method, op] : operations()) {
    if (kOpenPaths.count(path)) {
      EXPECT_EQ(op->value("security", json()), json::array()) << method << " " << path << " should be open";
      EXPECT_FALSE(op->at("responses").contains("401")) << method << " " << path;
    } else {
      EXPECT_EQ(path.rfind("/v1/", 0), 0u) << path;
      EXPECT_FALSE(op->contains("security")) << method << " " << path << " overrides the bearer requirement";
      EXPECT_TRUE(op->at("responses").contains("401")) << method << " " << path;
    }
  }
}

TEST(OpenApi, DocumentsTheDetailsTheServerImplements) {
  const json& doc = openapi_document();
  const json& paths = doc.at("paths");
  auto param_names = [&](const json& op, const json& item) {
    std::set<std::string> names;
    for (const json* list : {&item, &op}) {
      if (!list->contains("parameters")) continue;
      for (const json& p : (*list)["parameters"]) names.insert(deref(doc, p).at("name").get<std::string>());
    }
    return names;
  };
  auto codes = [](const json& op) {
    std::set<std::string> c;
    for (const auto& [code, r] : op.at("responses").items()) c.insert(code);
    return c;
  };
  auto has = [](const std::set<std::string>& s, std::initializer_list<const char*> want) {
    return std::all_of(want.begin(), want.end(), [&](const char* w) { return s.count(w) > 0; });
  };

  const json& post_jobs = paths["/v1/jobs"]["post"];
  EXPECT_TRUE(has(param_names(post_jobs, paths["/v1/jobs"]), {"strict", "depth_limit_color"}));
  EXPECT_TRUE(has(codes(post_jobs), {"202", "400", "401", "405", "413", "415", "429", "503"}));
  const json& body = deref(doc, post_jobs.at("requestBody"));
  EXPECT_EQ(body.at("content").at("application/json").at("schema").at("$ref"), "#/components/schemas/Scene");
  EXPECT_TRUE(body.at("content").contains("text/plain"));
  EXPECT_TRUE(post_jobs["responses"]["202"]["headers"].contains("Location"));
  EXPECT_TRUE(deref(doc, post_jobs["responses"]["429"])["headers"].contains("Retry-After"));

  const json& list = paths["/v1/jobs"]["get"];
  EXPECT_TRUE(has(param_names(list, paths["/v1/jobs"]), {"limit", "state"}));
  const json limit = deref(doc, deref(doc, list["parameters"][0]).at("schema"));
  EXPECT_EQ(limit.at("minimum"), 1);
  EXPECT_EQ(limit.at("maximum"), 1000);
  EXPECT_EQ(limit.at("default"), 50);

  for (const char* p : {"/v1/jobs/{id}/image.png", "/v1/jobs/{id}/image.ppm", "/v1/jobs/{id}/image.pfm",
                        "/v1/jobs/{id}/image.f32"}) {
    const json& op = paths[p]["get"];
    EXPECT_TRUE(has(codes(op), {"200", "304", "404", "409", "410"})) << p;
    EXPECT_TRUE(param_names(op, paths[p]).count("If-None-Match")) << p;
    const json& ok = deref(doc, op["responses"]["200"]);  // the image routes share their 200s as components
    EXPECT_TRUE(ok["headers"].contains("ETag")) << p;
    EXPECT_TRUE(ok["headers"].contains("X-Image-Channels")) << p;
    EXPECT_TRUE(deref(doc, op["responses"]["409"])["content"]["application/problem+json"].dump().find("state") !=
                std::string::npos)
        << p;
  }
  EXPECT_TRUE(deref(doc, paths["/v1/jobs/{id}/image.png"]["get"]["responses"]["200"])["content"].contains("image/png"));
  EXPECT_TRUE(deref(doc, paths["/v1/jobs/{id}/image.ppm"]["get"]["responses"]["200"])["content"].contains("image/x-portable-pixmap"));
  EXPECT_TRUE(deref(doc, paths["/v1/jobs/{id}/image.pfm"]["get"]["responses"]["200"])["content"].contains("image/x-portable-floatmap"));
  EXPECT_TRUE(deref(doc, paths["/v1/jobs/{id}/image.f32"]["get"]["responses"]["200"])["content"].contains("application/octet-stream"));

  const json& events = paths["/v1/jobs/{id}/events"]["get"];
  EXPECT_TRUE(events["responses"]["200"]["content"].contains("text/event-stream"));
  EXPECT_TRUE(param_names(events, paths["/v1/jobs/{id}/events"]).count("Last-Event-ID"));
  EXPECT_TRUE(has(codes(events), {"200", "404", "410", "503"}));

  const json& compare = paths["/v1/jobs/{id}/compare"]["post"];
  EXPECT_TRUE(param_names(compare, paths["/v1/jobs/{id}/compare"]).count("threshold"));
  EXPECT_TRUE(has(codes(compare), {"200", "400", "404", "409", "410", "413", "422"}));
  EXPECT_TRUE(compare["requestBody"]["content"].contains("image/png"));
  EXPECT_TRUE(compare["requestBody"]["content"].contains("image/x-portable-pixmap"));

  const json& render = paths["/v1/render"]["post"];
  EXPECT_TRUE(has(param_names(render, paths["/v1/render"]), {"strict", "depth_limit_color", "format", "timeout_ms"}));
  EXPECT_TRUE(has(codes(render), {"200", "400", "401", "413", "415", "429", "500", "503"}));
  EXPECT_TRUE(render["responses"]["200"]["headers"].contains("X-Job-Id"));
  EXPECT_TRUE(render["responses"]["503"]["headers"].contains("Location"));
  // Past timeout_ms the job goes on: 202 with its Location and status.
  EXPECT_TRUE(render["responses"]["202"]["headers"].contains("Location"));
  EXPECT_EQ(render["responses"]["202"]["content"]["application/json"]["schema"]["$ref"], "#/components/schemas/JobStatus");

  // Image routes: one byte range (206 with Content-Range, 416 past the end).
  for (const char* p : {"/v1/jobs/{id}/image.png", "/v1/jobs/{id}/image.ppm", "/v1/jobs/{id}/image.pfm",
                        "/v1/jobs/{id}/image.f32"}) {
    const json& op = paths[p]["get"];
    EXPECT_TRUE(has(codes(op), {"206", "416"})) << p;
    EXPECT_TRUE(param_names(op, paths[p]).count("Range")) << p;
    EXPECT_TRUE(deref(doc, op["responses"]["206"])["headers"].contains("Content-Range")) << p;
    EXPECT_TRUE(deref(doc, op["responses"]["200"])["headers"].contains("Accept-Ranges")) << p;
  }
  // The gallery's thumbnail: a PNG with an ETag, 409 before the job succeeded.
  const json& thumb = paths["/v1/jobs/{id}/thumb.png"]["get"];
  EXPECT_TRUE(has(codes(thumb), {"200", "304", "404", "409", "410"}));
  EXPECT_TRUE(thumb["responses"]["200"]["content"].contains("image/png"));
  EXPECT_TRUE(thumb["responses"]["200"]["headers"].contains("ETag"));
  // Problem types resolve to a page.
  EXPECT_TRUE(paths["/problems/{type}"]["get"]["responses"]["200"]["content"].contains("text/html"));
  for (const char* ct : {"image/png", "image/x-portable-pixmap", "image/x-portable-floatmap", "application/octet-stream"}) {
    EXPECT_TRUE(render["responses"]["200"]["content"].contains(ct)) << ct;
  }

  EXPECT_TRUE(paths["/v1/scene.schema.json"]["get"]["responses"]["200"]["content"].contains("application/schema+json"));
  EXPECT_TRUE(paths["/metrics"]["get"]["responses"]["200"]["content"].contains("text/plain; version=0.0.4"));
  EXPECT_TRUE(paths["/"]["get"]["responses"]["200"]["content"].contains("text/html"));
  EXPECT_TRUE(has(codes(paths["/readyz"]["get"]), {"200", "503"}));
  EXPECT_TRUE(has(codes(paths["/v1/jobs/{id}"]["delete"]), {"200", "404", "410"}));
  for (const char* s : {"Scene", "JobStatus", "Problem", "CompareResult", "JobList"}) {
    EXPECT_TRUE(doc["components"]["schemas"].contains(s)) << s;
  }
}

TEST(OpenApi, SceneComponentIsTheSceneSchema) {
  json expected = scene_json_schema();
  expected.erase("$schema");
  expected.erase("$id");
  json component = openapi_document().at("components").at("schemas").at("Scene");
  // Inside the OpenAPI document the $defs live under components/schemas/Scene.
  std::function<void(json&)> unbase = [&](json& j) {
    if (j.is_object()) {
      for (auto& [k, v] : j.items()) {
        if (k == "$ref" && v.is_string()) {
          std::string ref = v.get<std::string>();
          const std::string from = "#/components/schemas/Scene/";
          if (ref.rfind(from, 0) == 0) v = "#/" + ref.substr(from.size());
        } else {
          unbase(v);
        }
      }
    } else if (j.is_array()) {
      for (auto& v : j) unbase(v);
    }
  };
  unbase(component);
  EXPECT_EQ(component, expected);
}

// Every "integrator" member of `j` that is a schema with an enum, or a
// parameter whose schema has one: (location, enum).
void collect_integrator_enums(const json& j, const std::string& at, std::vector<std::pair<std::string, json>>& out) {
  if (j.is_object()) {
    const auto name = j.find("name");
    if (name != j.end() && *name == "integrator" && j.contains("schema") && j["schema"].contains("enum")) {
      out.emplace_back(at + "/schema", j["schema"]["enum"]);
    }
    for (const auto& [k, v] : j.items()) {
      if (k == "integrator" && v.is_object() && v.contains("enum")) out.emplace_back(at + "/" + k, v["enum"]);
      collect_integrator_enums(v, at + "/" + k, out);
    }
  } else if (j.is_array()) {
    for (std::size_t i = 0; i < j.size(); ++i) collect_integrator_enums(j[i], at + "/" + std::to_string(i), out);
  }
}

// The integrator enums (JobStatus.integrator, the integrator parameter, the
// scene's integrator) list exactly the traits table's names, in its order:
// in the served documents and in the files they are built from.
TEST(OpenApi, IntegratorEnumsAreTheTraitsTablesNames) {
  json names = json::array();
  for (const rt::IntegratorTraits& t : rt::kIntegratorTraits) names.push_back(std::string(t.name));
  // (document, how many integrator enums it has): the served OpenAPI
  // document has JobStatus's, the parameter's and the Scene component's.
  const std::vector<std::tuple<std::string, json, std::size_t>> docs = {
      {"served openapi.json", openapi_document(), 3},
      {"served scene.schema.json", scene_json_schema(), 1},
      {"api/schemas/openapi.json", json::parse(read_text(RT_SCHEMAS_DIR "/openapi.json")), 2},
      {"api/schemas/scene.schema.json", json::parse(read_text(RT_SCHEMAS_DIR "/scene.schema.json")), 1},
  };
  for (const auto& [name, doc, count] : docs) {
    std::vector<std::pair<std::string, json>> enums;
    collect_integrator_enums(doc, "", enums);
    EXPECT_EQ(enums.size(), count) << name;
    for (const auto& [at, e] : enums) EXPECT_EQ(e, names) << name << " " << at;
  }
}

TEST(OpenApi, JobStatusSchemaNamesEveryFieldJobToJsonWrites) {
  const json& s = openapi_document().at("components").at("schemas").at("JobStatus");
  std::set<std::string> props, required;
  for (const auto& [k, v] : s.at("properties").items()) props.insert(k);
  for (const auto& k : s.at("required")) required.insert(k.get<std::string>());
  EXPECT_EQ(props, required) << "every member is always written";
#ifdef RT_HAVE_RT_API
  rt::api::JobStatus st;
  st.id = "j1";
  const json body = rt::api::job_to_json(st);
  std::set<std::string> written;
  for (const auto& [k, v] : body.items()) written.insert(k);
  EXPECT_EQ(props, written);
  std::set<std::string> links_written, links_documented;
  for (const auto& [k, v] : body.at("links").items()) links_written.insert(k);
  const json& links = deref(openapi_document(), s.at("properties").at("links"));
  for (const auto& [k, v] : links.at("properties").items()) links_documented.insert(k);
  EXPECT_EQ(links_written, links_documented);
#else
  const std::set<std::string> written = {"id",  "state",    "progress", "width",    "height", "created_at",
                                         "started_at", "finished_at", "render_ms", "rays", "integrator", "warnings",
                                         "error", "key", "shared", "links"};
  EXPECT_EQ(props, written);
#endif
}

#ifdef RT_HAVE_RT_API
TEST(OpenApi, ProblemSchemaNamesEveryMemberProblemsWrite) {
  const json& s = openapi_document().at("components").at("schemas").at("Problem");
  const rt::api::SceneDecode bad = rt::api::decode_json_scene(R"({"width": 0, "height": 1})");
  const json p = rt::api::scene_problem(bad).to_json();
  for (const auto& k : s.at("required")) EXPECT_TRUE(p.contains(k.get<std::string>())) << k;
  for (const auto& [k, v] : p.items()) EXPECT_TRUE(s.at("properties").contains(k)) << k;
}
#endif

// ---- the scene schema against the decoder ----

const json& scene_defs() { return scene_json_schema().at("$defs"); }

// The object schemas of the scene and where each sits in every-key.json.
std::vector<std::pair<std::string, const json*>> object_schemas() {
  const json& d = scene_defs();
  return {{"", &scene_json_schema()},           {"/camera", &d.at("camera")},
          {"/lights/0", &d.at("directional_light")}, {"/lights/1", &d.at("point_light")},
          {"/objects/0", &d.at("ellipsoid")},   {"/objects/1", &d.at("plane")},
          {"/objects/2", &d.at("box")}};
}

json every_key_scene() {
  return json::parse(read_text(std::filesystem::path(RT_API_TEST_DATA) / "valid" / "every-key.json"));
}

bool has_error_at(const rt::api::SceneDecode& d, const std::string& pointer, std::string_view message_start) {
  return std::any_of(d.errors.begin(), d.errors.end(), [&](const rt::api::SceneIssue& i) {
    return i.pointer == pointer && i.message.rfind(message_start, 0) == 0;
  });
}

TEST(SceneSchema, IsDraft202012WithItsId) {
  const json& s = scene_json_schema();
  EXPECT_EQ(s.at("$schema"), "https://json-schema.org/draft/2020-12/schema");
  EXPECT_EQ(s.at("$id"), "/v1/scene.schema.json");
  EXPECT_EQ(s.at("type"), "object");
}

TEST(SceneSchema, EveryObjectSchemaForbidsOtherKeys) {
  for (const auto& [where, schema] : object_schemas()) {
    EXPECT_EQ(schema->at("type"), "object") << where;
    EXPECT_EQ(schema->at("additionalProperties"), false) << where;
  }
  // And there are no other object schemas that could let keys through.
  std::function<void(const json&, const std::string&)> walk = [&](const json& j, const std::string& at) {
    if (!j.is_object()) return;
    if (j.value("type", json()) == "object") {
      EXPECT_EQ(j.value("additionalProperties", json(true)), false) << at;
    }
    for (const auto& [k, v] : j.items()) {
      if (k != "examples" && k != "default") walk(v, at + "/" + k);
    }
  };
  walk(scene_json_schema(), "");
}

TEST(SceneSchema, AllowedKeysAreTheKeysTheDecoderKnows) {
  const json base = every_key_scene();
  ASSERT_TRUE(rt::api::decode_json_scene(base.dump()).ok());
  // Candidates: every property name anywhere in the schema, and a few near misses.
  std::set<std::string> candidates = {"bogus", "Width", "colour", "fov_y", "samples", "id", "$id", "normals"};
  for (const auto& [where, schema] : object_schemas()) {
    for (const auto& [k, v] : schema->at("properties").items()) candidates.insert(k);
  }
  for (const auto& [where, schema] : object_schemas()) {
    const json& props = schema->at("properties");
    for (const std::string& key : candidates) {
      json scene = base;
      json& obj = scene.at(json::json_pointer(where));
      if (obj.contains(key)) continue;  // present and accepted: the base scene decodes
      obj[key] = json::array({1, 1, 1});
      const rt::api::SceneDecode d = rt::api::decode_json_scene(scene.dump());
      const bool unknown = has_error_at(d, where + "/" + key, "unknown key");
      EXPECT_EQ(unknown, !props.contains(key)) << where << " key " << key;
    }
    // Every documented key is in the every-key scene, so each is accepted
    // there; but "meshes", whose index ranges no schema can check (the
    // mutations of validate_openapi.py would find the two disagreeing): the
    // mesh keys have their own scene below.
    for (const auto& [k, v] : props.items()) {
      if (where.empty() && k == "meshes") continue;
      EXPECT_TRUE(base.at(json::json_pointer(where)).contains(k)) << where << "/" << k << " missing from every-key.json";
    }
  }
}

TEST(SceneSchema, MeshKeysAreTheKeysTheDecoderKnows) {
  const auto data = std::filesystem::path(RT_API_TEST_DATA) / "valid";
  const json own = json::parse(read_text(data / "triangle-and-mesh.json"));
  const json shared = json::parse(read_text(data / "shared-mesh.json"));
  ASSERT_TRUE(rt::api::decode_json_scene(own.dump()).ok());
  ASSERT_TRUE(rt::api::decode_json_scene(shared.dump()).ok());
  const json& d = scene_defs();
  const std::vector<std::tuple<const json*, std::string, const json*>> cases = {
      {&own, "/objects/0", &d.at("triangle")},
      {&own, "/objects/1", &d.at("mesh")},
      {&shared, "/objects/1", &d.at("mesh")},
      {&shared, "/meshes/0", &d.at("mesh_data")}};
  for (const auto& [base, where, schema] : cases) {
    const json& props = schema->at("properties");
    for (const std::string key : {"bogus", "vertices", "positions", "indices", "normals", "mesh", "linear", "radii",
                                  "position", "rotation", "color", "emission", "material", "ior", "type", "meshes"}) {
      json scene = *base;
      json& obj = scene.at(json::json_pointer(where));
      if (obj.contains(key)) continue;
      obj[key] = json::array({1, 1, 1});
      const rt::api::SceneDecode dec = rt::api::decode_json_scene(scene.dump());
      EXPECT_EQ(has_error_at(dec, where + "/" + key, "unknown key"), !props.contains(key)) << where << " key " << key;
    }
    // Each documented key is in one of the two scenes ("mesh" and the arrays exclude each other).
    for (const auto& [k, v] : props.items()) {
      const auto has = [&](const json& scene) {
        const json::json_pointer p(where);
        return scene.contains(p) && scene.at(p).contains(k);
      };
      EXPECT_TRUE(has(own) || has(shared))
          << where << "/" << k;
    }
  }
}

TEST(SceneSchema, RequiredKeysAreTheKeysTheDecoderRequires) {
  const json base = every_key_scene();
  for (const auto& [where, schema] : object_schemas()) {
    std::set<std::string> required;
    for (const auto& k : schema->at("required")) required.insert(k.get<std::string>());
    for (const auto& [key, v] : base.at(json::json_pointer(where)).items()) {
      json scene = base;
      scene.at(json::json_pointer(where)).erase(key);
      const rt::api::SceneDecode d = rt::api::decode_json_scene(scene.dump());
      EXPECT_EQ(!d.ok(), required.count(key) > 0) << where << ": without " << key;
    }
  }
}

TEST(SceneSchema, DefaultsAreTheDecodersDefaults) {
  const json minimal = json::parse(R"({
    "width": 2, "height": 2,
    "camera": {"position": [0, 0, 0], "right": [1, 0, 0], "up": [0, 1, 0], "forward": [0, 0, -1], "fov_x": 1},
    "lights": [{"type": "point", "position": [0, 1, 0], "intensity": [1, 1, 1]}],
    "objects": [{"type": "ellipsoid", "radii": [1, 1, 1]}, {"type": "plane", "normal": [0, 1, 0]},
                {"type": "box", "half_size": [1, 1, 1]}]
  })");
  const rt::api::SceneDecode d = rt::api::decode_json_scene(minimal.dump());
  ASSERT_TRUE(d.ok());
  const json explicit_scene = rt::api::encode_json_scene(*d.scene);
  const json& schema = scene_json_schema();
  auto check = [&](const json& props, const json& encoded, const std::string& where) {
    int with_default = 0;
    for (const auto& [k, v] : props.items()) {
      const json& p = with_member(schema, v, "default");
      if (!p.contains("default") || (where.empty() && (k == "lights" || k == "objects"))) continue;
      // The keys of homework 3 are left out at their defaults, so older
      // scenes keep their canonical bytes and job keys (api/codecs/scene_json.cpp).
      if ((k == "samples" || k == "emission") && !encoded.contains(k)) continue;
      // "meshes" is written only when a mesh is placed twice (or out of order).
      if (k == "meshes" && !encoded.contains(k)) continue;
      ++with_default;
      EXPECT_TRUE(encoded.contains(k)) << where << "/" << k;
      if (encoded.contains(k)) {
        EXPECT_EQ(encoded[k], p["default"]) << where << "/" << k;
      }
    }
    return with_default;
  };
  EXPECT_EQ(check(schema.at("properties"), explicit_scene, ""), 4);  // background, integrator, ray_depth, ambient
  EXPECT_EQ(check(scene_defs().at("point_light").at("properties"), explicit_scene["lights"][0], "/lights/0"), 1);
  EXPECT_EQ(check(scene_defs().at("ellipsoid").at("properties"), explicit_scene["objects"][0], "/objects/0"), 5);
  EXPECT_EQ(check(scene_defs().at("plane").at("properties"), explicit_scene["objects"][1], "/objects/1"), 5);
  EXPECT_EQ(check(scene_defs().at("box").at("properties"), explicit_scene["objects"][2], "/objects/2"), 5);
}

TEST(SceneSchema, EveryParameterIsDocumented) {
  const json& schema = scene_json_schema();
  for (const auto& [where, s] : object_schemas()) {
    for (const auto& [k, v] : s->at("properties").items()) {
      if (k == "type") continue;
      const json& p = with_member(schema, v, "description");
      EXPECT_TRUE(p.contains("title")) << where << "/" << k;
      EXPECT_FALSE(p.value("description", "").empty()) << where << "/" << k;
    }
  }
  EXPECT_NE(schema["properties"]["width"]["description"].get<std::string>().find("pixels"), std::string::npos);
  EXPECT_NE(schema["properties"]["height"]["description"].get<std::string>().find("pixels"), std::string::npos);
  EXPECT_NE(scene_defs()["camera"]["properties"]["fov_x"]["description"].get<std::string>().find("radians"),
            std::string::npos);
}

// The decoder's side of validate_openapi.py's scene files: the schema must
// say the same (checked there).
TEST(SceneSchema, DecoderAcceptsTheValidAndRejectsTheInvalidSceneFiles) {
  const std::filesystem::path data = RT_API_TEST_DATA;
  int n = 0;
  for (const char* dir : {"valid", "invalid", "over-limit"}) {
    for (const auto& e : std::filesystem::directory_iterator(data / dir)) {
      if (e.path().extension() != ".json") continue;
      ++n;
      const rt::api::SceneDecode d = rt::api::decode_json_scene(read_text(e.path()));
      const std::string name = std::string(dir) + "/" + e.path().filename().string();
      if (std::string(dir) == "valid") {
        EXPECT_TRUE(d.ok()) << name << ": " << (d.errors.empty() ? "" : rt::api::describe(d.errors.front()));
      } else if (std::string(dir) == "invalid") {
        EXPECT_FALSE(d.ok()) << name;
        EXPECT_FALSE(d.over_limit) << name;
      } else {
        EXPECT_TRUE(d.over_limit) << name;
      }
    }
  }
  EXPECT_GE(n, 40);
}

}  // namespace
