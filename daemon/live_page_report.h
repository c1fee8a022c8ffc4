// SPDX-License-Identifier: Apache-2.0
// The HTML report of a daemon solve: the generator of `plumb report` (Python, tools/report/)
// run as a child process on the solve's calibration.json + observations.csv, without blocking
// the main loop (Poll() reaps it). A report that cannot be made is a warning, never a failed
// solve.
#pragma once

#include <sys/types.h>

#include <chrono>
#include <memory>
#include <optional>
#include <string>

#include "daemon/config.h"
#include "solver/status.h"

namespace plumb::plumbd {

// The Python and the package folder of the generator for `config` (see ReportConfig): "" in
// package_dir when none is found.
struct ReportGenerator {
  std::string python;
  std::string package_dir;
};
ReportGenerator FindReportGenerator(const ReportConfig& config);

// One report being made; not thread-safe (the main loop owns it).
class ReportJob {
 public:
  // Starts `python -m plumb_report calibration_json --observations observations_csv --out
  // out_html`, its output in out_html + ".log". FailedPrecondition when no generator is found,
  // Internal when the process cannot be started.
  static StatusOr<std::unique_ptr<ReportJob>> Start(const ReportConfig& config,
                                                    const std::string& calibration_json,
                                                    const std::string& observations_csv,
                                                    const std::string& out_html);
  ~ReportJob();  // Kills and reaps a generator still running.
  ReportJob(const ReportJob&) = delete;
  ReportJob& operator=(const ReportJob&) = delete;

  // Not yet finished: nullopt. Finished: Ok with the report written, else why not (exit code
  // and the last line of its log, or the timeout).
  std::optional<Status> Poll();
  const std::string& out_html() const { return out_html_; }

 private:
  ReportJob() = default;
  pid_t pid_ = -1;
  std::string out_html_;
  std::chrono::steady_clock::time_point deadline_;
};

}  // namespace plumb::plumbd
