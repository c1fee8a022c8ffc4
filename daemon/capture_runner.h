// SPDX-License-Identifier: Apache-2.0
// The capture half of plumbd: opens the configured cameras, runs one grab thread and one bead
// tracker per camera, and hands every identified observation to a publisher (LCM
// bead_observation_t on the observations channel). Frames keep being grabbed while not
// collecting (so that drops are counted honestly) but are only tracked while collecting, or, for
// the bumped-camera watch after a calibration, one frame per watch interval (SetWatching). A camera
// that vanishes (unplugged, its fake camera process stopped) is reopened with backoff, 0.5 s
// doubling to 10 s, while the others go on; its status says since when it is lost.
#pragma once

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "capture/frame_source.h"
#include "daemon/config.h"
#include "plumb/bead_observation_t.hpp"
#include "solver/status.h"

namespace plumb::plumbd {

struct CameraCaptureInfo {
  std::string id;
  std::string backend;
  int width = 0;  // Known after the first frame (or from the config).
  int height = 0;
  CaptureStats stats;              // Of the source.
  int64_t frames_tracked = 0;      // Frames given to the tracker.
  int64_t observations = 0;        // Observations published (string identified).
  int64_t tracker_errors = 0;      // Frames the tracker refused.
  bool running = true;             // False once the camera failed (or while it is lost).
  bool ended = false;              // Its source ended (a recording).
  double frame_rate_hz = 0;        // Measured by the grab thread.
  std::string error;               // Why it failed; for a lost camera, since when and the retries.
  int64_t lost_since_unix_ns = 0;  // Lost (being reopened) since then; 0 while running.
  uint64_t reopens = 0;            // Times it came back.
};

class CaptureRunner {
 public:
  // Called from the camera threads (concurrently): must be thread-safe.
  using PublishFn = std::function<void(const bead_observation_t& observation)>;

  // Initializes the backends, opens and starts every camera of the config (device "*" expands to
  // every device its backend enumerates). A camera that cannot be opened is reported and left
  // out; kUnavailable (naming each failure) when none could be opened.
  static StatusOr<std::unique_ptr<CaptureRunner>> Start(const DaemonConfig& config,
                                                        PublishFn publish);
  ~CaptureRunner();

  // Thread-safe. While collecting, frames are tracked and observations published with `hanging`.
  void SetCollecting(bool collecting, int hanging);
  // Thread-safe. While not collecting, track one frame per `interval_s` per camera (counted in
  // frames of its counter: cameras that count the same frames pick the same instants) and
  // publish its observation, for the bumped-camera watch; 0 = track nothing while not
  // collecting.
  void SetWatching(double interval_s);
  // Thread-safe snapshot, in camera order.
  std::vector<CameraCaptureInfo> Cameras() const;
  // Warnings from opening (cameras left out).
  const std::vector<std::string>& warnings() const;
  // Stops the threads and closes the cameras (also done by the destructor).
  void Stop();

  class Impl;

 private:
  explicit CaptureRunner(std::unique_ptr<Impl> impl);
  std::map<std::string, std::unique_ptr<Backend>> backends_;  // Outlive the sources.
  std::unique_ptr<Impl> impl_;
};

}  // namespace plumb::plumbd
