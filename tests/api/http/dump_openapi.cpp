// Hands the service's self-description and the scene decoder to
// validate_openapi.py, which checks them with python3-jsonschema:
//
//   rt-dump-openapi docs OUTDIR           openapi.json and scene.schema.json
//   rt-dump-openapi decode FILE...        the JSON decoder's verdict on each file, as JSON on stdout
//   rt-dump-openapi text-to-json IN OUT   a course text scene as a JSON scene
//   rt-dump-openapi samples OUT           bodies the server writes (job status, problems), when built with rt_api

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <iterator>
#include <string>

#include <nlohmann/json.hpp>

#include "api/http/openapi.h"
#include "api/codecs/scene_json.h"
#include "api/codecs/scene_text.h"

#ifdef RT_HAVE_RT_API
#include "api/http/job_json.h"
#include "api/http/problem.h"
#endif

namespace {

using nlohmann::json;

bool read_file(const std::string& path, std::string& out) {
  std::ifstream in(path, std::ios::binary);
  if (!in) return false;
  out.assign(std::istreambuf_iterator<char>(in), {});
  return true;
}

bool write_file(const std::filesystem::path& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
  return static_cast<bool>(out);
}

json issues(const std::vector<rt::api::SceneIssue>& v) {
  json a = json::array();
  for (const auto& i : v) a.push_back({{"line", i.line}, {"path", i.pointer}, {"message", i.message}});
  return a;
}

#ifdef RT_HAVE_RT_API
json samples() {
  using namespace rt::api;
  json out;
  const auto t0 = Clock::now();
  const SceneDecode text = decode_text_scene(
      "DIMENSIONS 4 3\nCAMERA_POSITION 0 0 0\nCAMERA_RIGHT 1 0 0\nCAMERA_UP 0 1 0\nCAMERA_FORWARD 0 0 -1\n"
      "CAMERA_FOV_X 1.5\nWOBBLE 3\nNEW_PRIMITIVE\nELLIPSOID 1 1 1 7\n");
  JobStatus queued;
  queued.id = "j000001abcdef0123";
  queued.width = 4;
  queued.height = 3;
  queued.created_at = t0;
  queued.warnings = text.warnings;
  queued.key = text.scene ? scene_key(*text.scene, {}) : std::string(64, '0');
  JobStatus done = queued;
  done.state = JobState::succeeded;
  done.progress = 1.0;
  done.started_at = t0;
  done.finished_at = t0;
  done.render_ms = 12.5;
  done.rays = 1234;
  done.shared = true;
  JobStatus failed = done;
  failed.state = JobState::failed;
  failed.error = JobError{"/problems/internal", "Internal error", "out of memory"};
  out["JobStatus"] = {job_to_json(queued), job_to_json(done), job_to_json(failed)};

  json problems = json::array();
  for (auto kind : {ErrorKind::bad_request, ErrorKind::invalid_scene, ErrorKind::unauthorized, ErrorKind::not_found,
                    ErrorKind::method_not_allowed, ErrorKind::conflict, ErrorKind::gone, ErrorKind::payload_too_large,
                    ErrorKind::unsupported_media_type, ErrorKind::unprocessable, ErrorKind::too_many_requests,
                    ErrorKind::internal, ErrorKind::unavailable}) {
    problems.push_back(Problem{kind, "detail", json::object()}.to_json());
  }
  Problem not_ready{ErrorKind::conflict, "job is running", json::object()};
  not_ready.extra["state"] = "running";
  problems.push_back(not_ready.to_json());
  problems.push_back(scene_problem(decode_json_scene(R"({"width": 0, "height": 1, "camera": 5, "x": 1})")).to_json());
  problems.push_back(scene_problem(decode_text_scene("DIMENSIONS 4\nWOBBLE\n")).to_json());
  problems.push_back(scene_problem(decode_json_scene(R"({"width": 99999, "height": 1})")).to_json());
  out["Problem"] = std::move(problems);
  out["NotReadyProblem"] = json::array({not_ready.to_json()});
  return out;
}
#endif

int usage() {
  std::cerr << "usage: rt-dump-openapi docs OUTDIR | decode FILE... | text-to-json IN OUT | samples OUT\n";
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  if (argc < 2) return usage();
  const std::string mode = argv[1];
  if (mode == "docs" && argc == 3) {
    const std::filesystem::path dir = argv[2];
    std::filesystem::create_directories(dir);
    const bool ok = write_file(dir / "openapi.json", rt::api::openapi_document().dump(2)) &&
                    write_file(dir / "scene.schema.json", rt::api::scene_json_schema().dump(2));
    return ok ? 0 : 1;
  }
  if (mode == "decode" && argc >= 3) {
    json verdicts = json::object();
    for (int i = 2; i < argc; ++i) {
      std::string text;
      if (!read_file(argv[i], text)) {
        std::cerr << "cannot read " << argv[i] << "\n";
        return 1;
      }
      const rt::api::SceneDecode d = rt::api::decode_json_scene(text);
      verdicts[argv[i]] = {{"ok", d.ok()}, {"over_limit", d.over_limit}, {"errors", issues(d.errors)}};
    }
    std::cout << verdicts.dump(1) << "\n";
    return 0;
  }
  if (mode == "text-to-json" && argc == 4) {
    std::string text;
    if (!read_file(argv[2], text)) return 1;
    const rt::api::SceneDecode d = rt::api::decode_text_scene(text);
    if (!d.ok()) {
      std::cerr << argv[2] << ": " << rt::api::describe(d.errors.front()) << "\n";
      return 1;
    }
    return write_file(argv[3], rt::api::encode_json_scene(*d.scene).dump(1)) ? 0 : 1;
  }
  if (mode == "samples" && argc == 3) {
#ifdef RT_HAVE_RT_API
    return write_file(argv[2], samples().dump(1)) ? 0 : 1;
#else
    return 3;  // built without rt_api: no samples
#endif
  }
  return usage();
}
