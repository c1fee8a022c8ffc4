// SPDX-License-Identifier: Apache-2.0
// plumbd's core: the state machine (idle -> collecting -> solving -> publishing -> idle), the
// LCM interfaces (commands in, observations in/out, status_v2_t at 1 Hz with the earlier
// releases' status layouts, calibration_t after every solve and periodically), persistence of
// the collection, and the systemd protocol.
//
// Threads: Run() is the main loop (LCM, signals, timers, watchdog) and owns all state; camera
// threads only publish observations; one worker thread runs a solve at a time and hands the
// result back to the main loop.
#pragma once

#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "daemon/config.h"
#include "solver/calibration.h"
#include "solver/dataset.h"
#include "solver/status.h"

namespace plumb::plumbd {

// What a solve and the files of a publication are made with; the defaults are plumb's
// Calibrate() and its CALIB.json + export writers. Tests may replace them.
struct DaemonHooks {
  std::function<StatusOr<Calibration>(const Dataset& dataset, const SolverConfig& config)> solve;
  // Writes calibration.json and the configured exports into `folder`.
  std::function<Status(const Calibration& calibration, const PublishConfig& config,
                       const std::string& folder)>
      write_files;
};
DaemonHooks DefaultHooks();

struct DaemonOptions {
  // Where the configuration came from, re-read on SIGHUP ("" = the embedded default).
  std::string config_path;
  std::vector<ConfigOverride> overrides;  // Re-applied on reload.
  std::string state_directory;            // Overrides the config's state_directory when set.
};

class Daemon {
 public:
  Daemon(DaemonConfig config, DaemonOptions options, DaemonHooks hooks = DefaultHooks());
  ~Daemon();
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;

  // Runs until SIGTERM or SIGINT (blocked in every thread and read through a signalfd; SIGHUP
  // reloads the configuration). Must be called from the main thread before any other thread is
  // started. Returns the error that prevented the start (LCM, state directory, cameras), or Ok
  // after a clean shutdown.
  Status Run();

 private:
  class Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace plumb::plumbd
