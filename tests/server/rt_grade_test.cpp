// rt-grade end to end: a program that calls rt-render passes; one that
// sleeps past its limit, crashes, writes garbage or nothing fails that case
// while the others still grade; references from a running rt-server.

#include <sys/stat.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "server_process.h"
#include "test_helpers.h"

namespace rt::test {
namespace {

namespace fs = std::filesystem;
using nlohmann::json;

struct GradeRun {
  int exit_code = -1;
  std::string output;
  json report;
  double seconds = 0;
};

fs::path work(const std::string& name) {
  const fs::path d = fs::path(RT_TEST_ARTIFACTS) / "rt_grade" / name;
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A POSIX shell program in `dir`: `body` runs before it hands over to rt-render.
std::string program(const fs::path& dir, const std::string& body) {
  const fs::path p = dir / "run.sh";
  std::ofstream(p) << "#!/bin/sh\n" << body << "\nexec " << RT_RENDER_BIN << " \"$1\" \"$2\"\n";
  ::chmod(p.c_str(), 0755);
  return p.string();
}

GradeRun grade(const fs::path& dir, const std::string& prog, const std::string& extra) {
  GradeRun g;
  const std::string cmd = std::string(RT_GRADE_BIN) + " --program " + prog + " --work-dir " + (dir / "w").string() +
                          " " + extra + " 2>&1";
  const auto start = std::chrono::steady_clock::now();
  FILE* p = ::popen(cmd.c_str(), "r");
  char buf[4096];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, p)) > 0) g.output.append(buf, n);
  const int st = ::pclose(p);
  g.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  g.exit_code = WIFEXITED(st) ? WEXITSTATUS(st) : -1;
  std::ifstream in(dir / "w" / "report.json");
  g.report = json::parse(in, nullptr, false);
  return g;
}

TEST(RtGrade, AProgramThatCallsRtRenderPassesEveryCase) {
  const fs::path dir = work("pass");
  const GradeRun g = grade(dir, program(dir, ""), "--homework 2 --count 3 --seed 200");
  EXPECT_EQ(g.exit_code, 0) << g.output;
  ASSERT_TRUE(g.report.is_object()) << g.output;
  EXPECT_EQ(g.report["passed"], true);
  EXPECT_EQ(g.report["score"], 1.0);
  ASSERT_EQ(g.report["cases"].size(), 3u);
  for (const auto& c : g.report["cases"]) {
    EXPECT_EQ(c["passed"], true) << c.dump();
    EXPECT_EQ(c["flip"], 0.0);
  }
  EXPECT_NE(g.output.find("3 of 3 graded cases passed"), std::string::npos) << g.output;
}

TEST(RtGrade, OverrunCrashGarbageAndNoOutputFailOnlyTheirCases) {
  const fs::path dir = work("faults");
  // Seeds 300..304: 301 sleeps past the limit (its child sleep too: the
  // whole group is killed), 302 crashes, 303 writes garbage, 304 writes nothing.
  const std::string body =
      "case \"$(head -1 \"$1\")\" in\n"
      "  *'seed 301') sleep 60 ;;\n"
      "  *'seed 302') kill -SEGV $$ ;;\n"
      "  *'seed 303') echo garbage > \"$2\"; exit 0 ;;\n"
      "  *'seed 304') echo 'rendering...'; exit 0 ;;\n"
      "esac";
  const GradeRun g = grade(dir, program(dir, body), "--homework 2 --count 5 --seed 300 --time-limit 2");
  EXPECT_EQ(g.exit_code, 1) << g.output;
  EXPECT_LT(g.seconds, 40) << "the sleeper was not killed at its limit";
  ASSERT_TRUE(g.report.is_object()) << g.output;
  const json& c = g.report["cases"];
  ASSERT_EQ(c.size(), 5u);
  EXPECT_EQ(c[0]["passed"], true) << c[0].dump();
  EXPECT_EQ(c[1]["passed"], false);
  EXPECT_NE(c[1]["reason"].get<std::string>().find("time limit of 2.0 s"), std::string::npos) << c[1]["reason"];
  EXPECT_NE(c[2]["reason"].get<std::string>().find("crashed (signal 11"), std::string::npos) << c[2]["reason"];
  EXPECT_NE(c[3]["reason"].get<std::string>().find("does not decode"), std::string::npos) << c[3]["reason"];
  EXPECT_NE(c[4]["reason"].get<std::string>().find("wrote no image"), std::string::npos) << c[4]["reason"];
  EXPECT_EQ(c[4]["stdout"], "rendering...\n");  // captured output
  EXPECT_EQ(g.report["passed"], false);
  EXPECT_EQ(g.report["score"], 0.2);
}

TEST(RtGrade, ReferencesFromARunningServerAndADarkerProgramFails) {
  ServerProcess server({}, "rt_grade_server");
  const fs::path dir = work("server");
  // A program whose images are 5 % darker (rt-render, then every byte
  // scaled in the PPM body): the grader must reject it.
  const fs::path p = dir / "dark.sh";
  std::ofstream(p) << "#!/bin/sh\n"
                   << RT_RENDER_BIN << " \"$1\" \"$2.ppm\" --format ppm || exit 1\n"
                   << "python3 -c \"import sys; d=open(sys.argv[1],'rb').read(); h=d.split(b'\\\\n',3); "
                      "b=bytes(round(v*0.95) for v in h[3]); open(sys.argv[2],'wb').write(b'\\\\n'.join(h[:3])+b'\\\\n'+b)\" "
                      "\"$2.ppm\" \"$2\"\n";
  ::chmod(p.c_str(), 0755);
  const std::string url = " --server http://127.0.0.1:" + std::to_string(server.port());
  const GradeRun good = grade(dir, program(dir, ""), "--homework 2 --count 2 --seed 400" + url);
  EXPECT_EQ(good.exit_code, 0) << good.output;
  EXPECT_EQ(good.report["references"], "http://127.0.0.1:" + std::to_string(server.port()));
  const GradeRun dark = grade(dir, p.string(), "--homework 2 --count 2 --seed 400" + url);
  EXPECT_EQ(dark.exit_code, 1) << dark.output;
  ASSERT_TRUE(dark.report.is_object()) << dark.output;
  for (const auto& c : dark.report["cases"]) {
    EXPECT_EQ(c["passed"], false) << c.dump();
    EXPECT_NE(c["reason"].get<std::string>().find("differ by more than 8"), std::string::npos) << c["reason"];
  }
}

TEST(RtGrade, BadUsageExitsTwo) {
  const fs::path dir = work("usage");
  EXPECT_EQ(grade(dir, "./x", "--homework 4 --count 1 --seed 1").exit_code, 2);
  EXPECT_EQ(grade(dir, "./x", "--homework 2 --count 0 --seed 1").exit_code, 2);
}

}  // namespace
}  // namespace rt::test
