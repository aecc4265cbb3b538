#pragma once

#include <atomic>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <thread>
#include <vector>

#include <unistd.h>

#include <gtest/gtest.h>
#include <httplib.h>
#include <nlohmann/json.hpp>

namespace rt::test {

inline std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

inline std::string data_file(const std::string& name) { return read_file(std::string(RT_TEST_DATA) + "/" + name); }

// The gate of `rt-server --hold-renders-while FILE`: while it is held, every
// render of that server waits before its first pixel (and a cancel, the time
// limit or shutdown still stop it). Tests that need a job to stay running,
// to outlast a time limit or to be cancelled mid-render use it instead of a
// render they hope is slow. Held from construction until release() or the
// end of the scope; hold() closes it again.
class RenderHold {
 public:
  explicit RenderHold(double from = 0.0) {
    static std::atomic<int> n{0};
    const auto dir = std::filesystem::path(RT_TEST_ARTIFACTS) / "holds";
    std::filesystem::create_directories(dir);
    path_ = (dir / ("hold-" + std::to_string(::getpid()) + "-" + std::to_string(n++))).string();
    hold(from);
  }
  ~RenderHold() { release(); }
  RenderHold(const RenderHold&) = delete;
  RenderHold& operator=(const RenderHold&) = delete;
  // The server flags that make a server wait on this gate.
  std::vector<std::string> args() const { return {"--hold-renders-while", path_}; }
  // Holds renders before their first pixel, or (from > 0) once that share of their work is done.
  void hold(double from = 0.0) { std::ofstream(path_) << from << "\n"; }
  void release() {
    std::error_code ec;
    std::filesystem::remove(path_, ec);
  }

 private:
  std::string path_;
};

// Appends `b` to `a` (server flags).
inline std::vector<std::string> operator+(std::vector<std::string> a, const std::vector<std::string>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

// Polls the job until its state is `state` (or the timeout passes, a guard
// against a hang only); whether it got there.
inline bool wait_state(httplib::Client& cli, const std::string& id, const std::string& state,
                       std::chrono::seconds timeout = std::chrono::seconds(60)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < deadline) {
    auto r = cli.Get(("/v1/jobs/" + id).c_str());
    if (r && r->status == 200 && nlohmann::json::parse(r->body)["state"] == state) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return false;
}

// A small whitted scene; `tag` changes the background so scenes differ (no sharing).
inline std::string small_scene(int w = 64, int h = 48, int tag = 0, int depth = 4) {
  return "DIMENSIONS " + std::to_string(w) + " " + std::to_string(h) + "\nRAY_DEPTH " + std::to_string(depth) +
         "\nBG_COLOR 0.5 0.5 " + std::to_string(1.0 + tag * 1e-3) +
         "\nAMBIENT_LIGHT 0.1 0.1 0.1\n"
         "CAMERA_POSITION 0 1 3\nCAMERA_RIGHT 1 0 0\nCAMERA_UP 0 1 0\nCAMERA_FORWARD 0 0 -1\nCAMERA_FOV_X 1.2\n"
         "NEW_LIGHT\nLIGHT_DIRECTION 0.3 1 0.5\nLIGHT_INTENSITY 1 1 1\n"
         "NEW_PRIMITIVE\nELLIPSOID 1 1 1\nPOSITION 0 1 -1\nCOLOR 1 0.5 0.25\n"
         "NEW_PRIMITIVE\nELLIPSOID 0.5 0.5 0.5\nPOSITION 1.2 0.5 0\nDIELECTRIC\nIOR 1.5\n"
         "NEW_PRIMITIVE\nPLANE 0 1 0\nCOLOR 0.3 0.3 0.3\nMETALLIC\n";
}

inline nlohmann::json json_of(const httplib::Result& r) {
  if (!r) return nullptr;
  return nlohmann::json::parse(r->body, nullptr, false);
}

// Polls the job until it is terminal (or the timeout passes); its last status.
inline nlohmann::json wait_terminal(httplib::Client& cli, const std::string& id,
                                    std::chrono::seconds timeout = std::chrono::seconds(60)) {
  const auto deadline = std::chrono::steady_clock::now() + timeout;
  nlohmann::json j;
  while (std::chrono::steady_clock::now() < deadline) {
    auto r = cli.Get(("/v1/jobs/" + id).c_str());
    if (r && r->status == 200) {
      j = nlohmann::json::parse(r->body);
      const std::string s = j["state"];
      if (s == "succeeded" || s == "failed" || s == "cancelled") return j;
    } else if (r) {
      return nlohmann::json{{"state", "http " + std::to_string(r->status)}};  // 404 / 410: nothing to wait for
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return j;
}

inline void expect_problem(const httplib::Result& r, int status) {
  ASSERT_TRUE(r) << "no response";
  EXPECT_EQ(r->status, status) << r->body;
  EXPECT_EQ(r->get_header_value("Content-Type"), "application/problem+json") << r->body;
  const auto j = nlohmann::json::parse(r->body, nullptr, false);
  ASSERT_TRUE(j.is_object()) << r->body;
  EXPECT_EQ(j.value("status", 0), status);
  EXPECT_TRUE(j.contains("type") && j.contains("title") && j.contains("detail")) << r->body;
}

}  // namespace rt::test
