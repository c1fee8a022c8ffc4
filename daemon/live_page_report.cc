// SPDX-License-Identifier: Apache-2.0
// Runs the report generator of `plumb report` as a child process (fork + execvpe, everything
// the child needs prepared before the fork) and reaps it from the main loop.
#include "daemon/live_page_report.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <vector>

#include "solver/io/text_file.h"

#ifndef PLUMB_REPORT_PYTHON
#define PLUMB_REPORT_PYTHON ""
#endif
#ifndef PLUMB_REPORT_SOURCE_DIR
#define PLUMB_REPORT_SOURCE_DIR ""
#endif

extern char** environ;

namespace plumb::plumbd {
namespace {

namespace fs = std::filesystem;

bool HasPackage(const fs::path& dir) {
  std::error_code ec;
  return !dir.empty() && fs::exists(dir / "plumb_report" / "__main__.py", ec);
}

// The last non-empty line of the generator's log (its error message).
std::string LastLine(const std::string& path) {
  StatusOr<std::string> text = io::ReadTextFile(path);
  if (!text.ok()) return "";
  std::string last;
  size_t start = 0;
  while (start < text->size()) {
    size_t end = text->find('\n', start);
    if (end == std::string::npos) end = text->size();
    const std::string line(io::Trim(std::string_view(*text).substr(start, end - start)));
    if (!line.empty()) last = line;
    start = end + 1;
  }
  return last;
}

}  // namespace

ReportGenerator FindReportGenerator(const ReportConfig& config) {
  ReportGenerator g;
  if (!config.python.empty()) {
    g.python = config.python;
  } else if (const char* env = std::getenv("PLUMB_PYTHON"); env != nullptr && *env != '\0') {
    g.python = env;
  } else if (::access(PLUMB_REPORT_PYTHON, X_OK) == 0) {
    g.python = PLUMB_REPORT_PYTHON;
  } else {
    g.python = "python3";
  }
  if (!config.package_dir.empty()) {
    g.package_dir = config.package_dir;
    return g;
  }
  if (const char* env = std::getenv("PLUMB_REPORT_DIR"); env != nullptr && *env != '\0') {
    g.package_dir = env;
    return g;
  }
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  if (!ec) {
    const fs::path installed = self.parent_path().parent_path() / "share" / "plumb" / "python";
    if (HasPackage(installed)) {
      g.package_dir = installed.string();
      return g;
    }
  }
  if (HasPackage(PLUMB_REPORT_SOURCE_DIR)) g.package_dir = PLUMB_REPORT_SOURCE_DIR;
  return g;
}

StatusOr<std::unique_ptr<ReportJob>> ReportJob::Start(const ReportConfig& config,
                                                      const std::string& calibration_json,
                                                      const std::string& observations_csv,
                                                      const std::string& out_html) {
  const ReportGenerator g = FindReportGenerator(config);
  if (g.package_dir.empty()) {
    return FailedPrecondition(
        "the report generator (Python package plumb_report) was not found: set "
        "report.package_dir");
  }
  std::vector<std::string> args = {
      g.python,         "-m",    "plumb_report", calibration_json, "--observations",
      observations_csv, "--out", out_html};
  std::vector<std::string> env_text;
  const char* old_path = std::getenv("PYTHONPATH");
  env_text.push_back("PYTHONPATH=" + g.package_dir +
                     (old_path != nullptr && *old_path != '\0' ? ":" + std::string(old_path) : ""));
  env_text.push_back("MPLBACKEND=Agg");
  for (char** e = environ; *e != nullptr; ++e) {
    if (std::strncmp(*e, "PYTHONPATH=", 11) != 0 && std::strncmp(*e, "MPLBACKEND=", 11) != 0) {
      env_text.emplace_back(*e);
    }
  }
  std::vector<char*> argv, envp;
  for (std::string& a : args) argv.push_back(a.data());
  argv.push_back(nullptr);
  for (std::string& e : env_text) envp.push_back(e.data());
  envp.push_back(nullptr);
  const std::string log_path = out_html + ".log";
  const int log_fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (log_fd < 0) return IoError("creating " + log_path + ": " + std::strerror(errno));
  const pid_t pid = ::fork();
  if (pid < 0) {
    ::close(log_fd);
    return Internal(std::string("fork for the report generator: ") + std::strerror(errno));
  }
  if (pid == 0) {
    // Only async-signal-safe calls from here: the parent has threads.
    sigset_t none;
    sigemptyset(&none);
    ::sigprocmask(SIG_SETMASK, &none, nullptr);  // plumbd blocks SIGTERM & co. in every thread.
    ::signal(SIGPIPE, SIG_DFL);
    const int devnull = ::open("/dev/null", O_RDONLY);
    if (devnull >= 0) ::dup2(devnull, 0);
    ::dup2(log_fd, 1);
    ::dup2(log_fd, 2);
    ::execvpe(argv[0], argv.data(), envp.data());
    const char msg[] = "plumbd: cannot run the report generator's Python\n";
    (void)!::write(2, msg, sizeof(msg) - 1);
    ::_exit(127);
  }
  ::close(log_fd);
  std::unique_ptr<ReportJob> job(new ReportJob());
  job->pid_ = pid;
  job->out_html_ = out_html;
  job->deadline_ = std::chrono::steady_clock::now() +
                   std::chrono::milliseconds(static_cast<int64_t>(config.timeout_s * 1000));
  return job;
}

ReportJob::~ReportJob() {
  if (pid_ > 0) {
    ::kill(pid_, SIGKILL);
    int status;
    ::waitpid(pid_, &status, 0);
  }
}

std::optional<Status> ReportJob::Poll() {
  if (pid_ <= 0) return Internal("the report job was already reaped");
  int status = 0;
  const pid_t r = ::waitpid(pid_, &status, WNOHANG);
  if (r == 0) {
    if (std::chrono::steady_clock::now() < deadline_) return std::nullopt;
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return DeadlineExceeded("the report generator ran past report.timeout_s and was stopped");
  }
  pid_ = -1;
  if (r < 0) return Internal(std::string("waitpid: ") + std::strerror(errno));
  if (WIFEXITED(status) && WEXITSTATUS(status) == 0) return Status::Ok();
  const std::string why = LastLine(out_html_ + ".log");
  return Internal("the report generator " +
                  (WIFEXITED(status) ? "exited with " + std::to_string(WEXITSTATUS(status))
                                     : "was killed by signal " + std::to_string(WTERMSIG(status))) +
                  (why.empty() ? "" : ": " + why) + " (log " + out_html_ + ".log)");
}

}  // namespace plumb::plumbd
