#pragma once
// Runs a program the way the course's bot does: PROGRAM ARGS..., in its own
// process group (so a script's children die with it), with a wall-clock
// limit and its standard output and error captured to files.

#include <chrono>
#include <string>
#include <vector>

namespace rt::server {

struct ProgramRun {
  bool started = false;        // false: fork or exec failed (see error)
  bool timed_out = false;      // killed (the whole group) at the limit
  bool signalled = false;      // ended by a signal (not ours)
  int signal = 0;
  int exit_code = -1;          // when it exited normally
  double seconds = 0.0;        // wall time
  std::string error;
  std::string stdout_head;     // the first bytes of its output (at most 4 KiB each)
  std::string stderr_head;
};

// argv[0] is the program. stdout/stderr go to the two paths (truncated).
[[nodiscard]] ProgramRun run_program(const std::vector<std::string>& argv, std::chrono::milliseconds limit,
                                     const std::string& stdout_path, const std::string& stderr_path);

}  // namespace rt::server
