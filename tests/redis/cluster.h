#pragma once
// A throwaway cluster for one test: its own redis-server on a free loopback
// port (no persistence), rt-server processes pointed at it (ServerProcess of
// tests/server), and `rt-server --worker-only` processes.

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <memory>
#include <string>
#include <vector>

#include "../server/server_process.h"
#include "../server/test_helpers.h"
#include "server/jobs/redis_client.h"

namespace rt::test {

// A loopback port nothing listens on right now.
inline int free_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  if (bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    close(fd);
    throw std::runtime_error("no free port");
  }
  close(fd);
  return ntohs(a.sin_port);
}

// A child process whose stdout is read until a line containing `ready` appears.
class Child {
 public:
  Child(std::vector<std::string> argv_s, const std::string& ready, const std::string& log_name) {
    const std::string program = argv_s[0];
    const Spawned child = spawn_logged(std::move(argv_s), log_name);
    pid_ = child.pid;
    out_fd_ = child.out_fd;
    log_path_ = child.log_path;
    const std::string text = read_until(out_fd_, ready);
    if (text.find(ready) == std::string::npos) {
      kill9();
      throw std::runtime_error(program + " did not get ready: '" + text + "' (see " + log_path_ + ")");
    }
  }
  ~Child() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
      while (pid_ > 0 && std::chrono::steady_clock::now() < deadline) {
        int status = 0;
        if (waitpid(pid_, &status, WNOHANG) == pid_) pid_ = -1;
        else std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      kill9();
    }
    if (out_fd_ >= 0) close(out_fd_);
  }
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;

  void kill9() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }
  [[nodiscard]] const std::string& log_path() const { return log_path_; }
  [[nodiscard]] pid_t pid() const { return pid_; }

 private:
  pid_t pid_ = -1;
  int out_fd_ = -1;
  std::string log_path_;
};

class RedisServer {
 public:
  explicit RedisServer(const std::string& name) : name_(name), port_(free_port()) {
    dir_ = (std::filesystem::path(RT_TEST_ARTIFACTS) / "redis" / name).string();
    std::filesystem::create_directories(dir_);
    start();
  }
  void start() {
    process_ = std::make_unique<Child>(
        std::vector<std::string>{RT_REDIS_SERVER_BIN, "--port", std::to_string(port_), "--bind", "127.0.0.1", "--save",
                                 "", "--appendonly", "no", "--dir", dir_, "--logfile", dir_ + "/redis.log"},
        "", "redis-" + name_);
    // Ready when it answers PING.
    server::RedisClient c(server::RedisEndpoint{"127.0.0.1", port_, 0, ""}, std::chrono::milliseconds(500));
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (std::chrono::steady_clock::now() < deadline) {
      if (c.command({"PING"}).text() == "PONG") return;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    throw std::runtime_error("redis-server did not answer PING on port " + std::to_string(port_));
  }
  void kill9() {
    if (process_) process_->kill9();
    process_.reset();
  }
  [[nodiscard]] std::string url() const {
    std::string u = "redis://127.0.0.1:";
    u += std::to_string(port_);
    return u;
  }
  [[nodiscard]] server::RedisClient client() const {
    return server::RedisClient(server::RedisEndpoint{"127.0.0.1", port_, 0, ""}, std::chrono::milliseconds(2000));
  }

 private:
  std::string name_;
  int port_;
  std::string dir_;
  std::unique_ptr<Child> process_;
};

// Tiles pending on the consumers of process `pid` (their names are host:pid:salt#thread).
inline long long pending_of(server::RedisClient& c, pid_t pid) {
  const server::RedisReply r = c.command({"XINFO", "CONSUMERS", "rt:tiles", "workers"});
  long long pending = 0;
  std::string tag = ":";
  tag += std::to_string(pid);
  tag += ':';
  for (const auto& consumer : r.elements) {
    std::string name;
    long long n = 0;
    for (std::size_t i = 0; i + 1 < consumer.size(); i += 2) {
      if (consumer.at(i).text() == "name") name = consumer.at(i + 1).text();
      if (consumer.at(i).text() == "pending") n = consumer.at(i + 1).as_int().value_or(0);
    }
    if (name.find(tag) != std::string::npos) pending += n;
  }
  return pending;
}

// Kills `worker` (SIGKILL) at a moment it holds a tile, so that a test of
// reclaiming or of the delivery limit always has a killed worker's tile to
// deal with (a worker is between tiles for about a millisecond of each): the
// worker is stopped (SIGSTOP) and killed if a tile is pending on it, else let
// go on (SIGCONT) and caught again a moment later. The tiles it held; 0 only
// when the guard, a hang guard, ran out.
inline long long kill9_holding_a_tile(server::RedisClient& c, Child& worker,
                                      std::chrono::seconds guard = std::chrono::seconds(30)) {
  const pid_t pid = worker.pid();
  const auto deadline = std::chrono::steady_clock::now() + guard;
  while (std::chrono::steady_clock::now() < deadline) {
    ::kill(pid, SIGSTOP);
    int status = 0;
    waitpid(pid, &status, WUNTRACED);  // stopped: its tiles stay as they are while we look
    const long long held = pending_of(c, pid);
    if (held > 0) {
      worker.kill9();
      return held;
    }
    ::kill(pid, SIGCONT);
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
  return 0;
}

// A `rt-server --worker-only` process.
inline std::unique_ptr<Child> start_worker(const RedisServer& redis, std::vector<std::string> extra, const std::string& name) {
  std::vector<std::string> argv = {RT_SERVER_BIN, "--worker-only", "--redis", redis.url()};
  argv.insert(argv.end(), extra.begin(), extra.end());
  return std::make_unique<Child>(std::move(argv), "worker ready", name);
}

// A field of n x n glass and mirror spheres over a mirror plane seen from
// above: dielectric paths split at every hit, so depth makes it heavy (at
// 640x480, depth 13 is a few seconds of one thread). `tag` makes scenes differ (no sharing).
inline std::string sphere_field(int tag, int w, int h, int depth, int n = 9) {
  std::string s = "DIMENSIONS " + std::to_string(w) + " " + std::to_string(h) + "\nRAY_DEPTH " + std::to_string(depth) +
                  "\nBG_COLOR 0.5 0.5 " + std::to_string(1.0 + tag * 1e-3) +
                  "\nAMBIENT_LIGHT 0.1 0.1 0.1\n"
                  "CAMERA_POSITION 0 3 3\nCAMERA_RIGHT 1 0 0\nCAMERA_UP 0 0.8 -0.6\nCAMERA_FORWARD 0 -0.6 -0.8\n"
                  "CAMERA_FOV_X 1.3\n"
                  "NEW_LIGHT\nLIGHT_DIRECTION 0.3 1 0.5\nLIGHT_INTENSITY 1 1 1\n"
                  "NEW_LIGHT\nLIGHT_DIRECTION -0.5 1 0.2\nLIGHT_INTENSITY 0.5 0.5 0.5\n"
                  "NEW_PRIMITIVE\nPLANE 0 1 0\nCOLOR 0.3 0.3 0.3\nMETALLIC\n";
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      s += "NEW_PRIMITIVE\nELLIPSOID 0.33 0.33 0.33\nPOSITION " + std::to_string((i - (n - 1) / 2.0) * 0.7) + " 0.35 " +
           std::to_string(-j * 0.7) + "\nCOLOR 0.9 0.7 0.5\n" + ((i + j) % 2 == 0 ? "DIELECTRIC\nIOR 1.5\n" : "METALLIC\n");
    }
  }
  return s;
}

// rt-render's PNG of the scene: the single-process reference.
inline std::string reference_png(const std::string& scene, const std::string& name) {
  const std::filesystem::path dir = std::filesystem::path(RT_TEST_ARTIFACTS) / "redis";
  std::filesystem::create_directories(dir);
  const std::string in = (dir / (name + ".txt")).string();
  const std::string out = (dir / (name + ".png")).string();
  std::ofstream(in, std::ios::binary) << scene;
  const std::string cmd = std::string(RT_RENDER_BIN) + " " + in + " " + out + " 2>/dev/null";
  if (std::system(cmd.c_str()) != 0) return {};
  return read_file(out);
}

inline std::string file_text(const std::string& path) { return read_file(path); }

}  // namespace rt::test
