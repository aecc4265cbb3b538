#pragma once
// Starts the real rt-server binary on a loopback ephemeral port for a test,
// and stops it (SIGTERM, then SIGKILL) when the scope ends.

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <optional>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include <httplib.h>

extern char** environ;

namespace rt::test {

// A child process of a test: stdout on a pipe the test reads, stderr in
// RT_TEST_ARTIFACTS/server-logs/<log_name>.log.
struct Spawned {
  pid_t pid = -1;
  int out_fd = -1;
  std::string log_path;
};

inline Spawned spawn_logged(std::vector<std::string> argv_s, const std::string& log_name) {
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  int out[2];
  if (pipe(out) != 0) throw std::runtime_error("pipe");
  const std::filesystem::path logs = std::filesystem::path(RT_TEST_ARTIFACTS) / "server-logs";
  std::filesystem::create_directories(logs);
  Spawned s;
  s.log_path = (logs / (log_name + ".log")).string();
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, out[1], STDOUT_FILENO);
  posix_spawn_file_actions_addclose(&fa, out[0]);
  posix_spawn_file_actions_addopen(&fa, STDERR_FILENO, s.log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  const int rc = posix_spawn(&s.pid, argv[0], &fa, nullptr, argv.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  close(out[1]);
  if (rc != 0) {
    close(out[0]);
    throw std::runtime_error("cannot start " + argv_s[0]);
  }
  s.out_fd = out[0];
  return s;
}

// Reads `fd` until `text` contains `needle` (or the stream ends, or 20 s
// pass); what was read.
inline std::string read_until(int fd, const std::string& needle) {
  std::string text;
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(20);
  while (text.find(needle) == std::string::npos && std::chrono::steady_clock::now() < deadline) {
    pollfd p{fd, POLLIN, 0};
    if (poll(&p, 1, 100) <= 0) continue;
    char buf[512];
    const ssize_t n = read(fd, buf, sizeof buf);
    if (n <= 0) break;
    text.append(buf, static_cast<std::size_t>(n));
  }
  return text;
}

class ServerProcess {
 public:
  // `log_name` names the file under RT_TEST_ARTIFACTS/server-logs/ that gets the server's stderr.
  explicit ServerProcess(std::vector<std::string> args, const std::string& log_name = "server") {
    std::vector<std::string> argv_s = {RT_SERVER_BIN, "--host", "127.0.0.1", "--port", "0",
                                       "--examples-dir", RT_EXAMPLES_DIR};
    argv_s.insert(argv_s.end(), args.begin(), args.end());
    const Spawned child = spawn_logged(std::move(argv_s), log_name);
    pid_ = child.pid;
    out_fd_ = child.out_fd;
    log_path_ = child.log_path;

    // First stdout line: "listening on http://127.0.0.1:PORT".
    const std::string line = read_until(out_fd_, "\n");
    const auto colon = line.rfind(':');
    if (line.find("listening on") == std::string::npos || colon == std::string::npos) {
      kill_now();
      throw std::runtime_error("rt-server did not start: '" + line + "'");
    }
    port_ = std::stoi(line.substr(colon + 1));
  }

  ~ServerProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGTERM);
      if (!wait_exit(std::chrono::seconds(10))) kill_now();
    }
    if (out_fd_ >= 0) close(out_fd_);
  }

  ServerProcess(const ServerProcess&) = delete;
  ServerProcess& operator=(const ServerProcess&) = delete;

  [[nodiscard]] int port() const { return port_; }
  [[nodiscard]] pid_t pid() const { return pid_; }
  [[nodiscard]] const std::string& log_path() const { return log_path_; }
  [[nodiscard]] httplib::Client client() const {
    httplib::Client c("127.0.0.1", port_);
    c.set_read_timeout(60, 0);
    c.set_connection_timeout(5, 0);
    return c;
  }

  void signal(int sig) const { ::kill(pid_, sig); }

  // Waits for the process to exit; its exit status when it did.
  std::optional<int> wait_exit(std::chrono::milliseconds timeout) {
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < deadline) {
      int status = 0;
      const pid_t r = waitpid(pid_, &status, WNOHANG);
      if (r == pid_) {
        pid_ = -1;
        return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return std::nullopt;
  }

 private:
  void kill_now() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGKILL);
    int status = 0;
    waitpid(pid_, &status, 0);
    pid_ = -1;
  }

  pid_t pid_ = -1;
  int out_fd_ = -1;
  int port_ = 0;
  std::string log_path_;
};

}  // namespace rt::test
