// SPDX-License-Identifier: Apache-2.0
// Shared helpers of the tests that run the real `plumb` binary: where it is, and running a
// command with its exit code and combined output.
#pragma once

#include <sys/wait.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

namespace plumb::cli_test {

// The plumb binary of this build: $PLUMB_BINARY_DIR/tools/plumb, else beside this test's
// folder (build/tests/ -> build/tools/plumb).
inline std::string PlumbBinary() {
  namespace fs = std::filesystem;
  const char* dir = std::getenv("PLUMB_BINARY_DIR");
  if (dir && fs::exists(fs::path(dir) / "tools" / "plumb")) {
    return (fs::path(dir) / "tools" / "plumb").string();
  }
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return (self.parent_path().parent_path() / "tools" / "plumb").string();
}

struct RunResult {
  int exit_code = -1;  // -1 when the command could not run or did not exit normally.
  std::string output;  // stdout and stderr.
};

// Runs `command` through the shell.
inline RunResult RunCommand(const std::string& command) {
  RunResult r;
  FILE* p = ::popen((command + " 2>&1").c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  while (std::fgets(buf, sizeof(buf), p)) r.output += buf;
  const int status = ::pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

// Runs `plumb ARGS`.
inline RunResult RunPlumb(const std::string& args) {
  return RunCommand(PlumbBinary() + " " + args);
}

}  // namespace plumb::cli_test
