// SPDX-License-Identifier: Apache-2.0
// Synchronized grabbing: one grab thread per camera, frames grouped into instants by the
// synchronizer, software triggers broadcast to the cameras that take them, and per-camera
// statistics (what the daemon publishes in status_t).
//
// A camera that fails (its source returns kUnavailable: unplugged, stopped answering) is reported
// in its CameraStatus and dropped from the group: the synchronizer stops waiting for it and the
// other cameras keep running. With `reopen`, its grab thread then closes the source and reopens
// the camera with exponential backoff (reopen_backoff doubling up to reopen_max_backoff); the
// status says since when it is lost and how often it was retried, and once reopened it rejoins
// the synchronizer. A camera whose source ends (kOutOfRange: end of a recording) is
// marked ended. A bad frame (any other error from NextFrame) is counted and grabbing goes on.
#pragma once

#include <atomic>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "capture/frame_source.h"
#include "capture/synchronizer.h"

namespace plumb {

struct CaptureGroupOptions {
  // How frames are grouped. `sync.camera_ids` is filled with the cameras in AddCamera() order
  // when left empty (then SyncedInstant::items follows that order).
  SynchronizerOptions sync;
  // Longest wait of one NextFrame() call on a grab thread; bounds how fast Stop() returns.
  std::chrono::milliseconds frame_timeout{500};
  // Software-trigger cameras are triggered together at this rate by a trigger thread; 0 = only
  // when TriggerAll() is called.
  double trigger_rate_hz = 0;
  // Synchronized instants waiting for NextInstant(); beyond this the oldest is dropped (counted
  // in instants_overflowed()), so a slow consumer cannot hold every driver buffer.
  size_t max_ready_instants = 16;
  // Called on the camera's grab thread with every frame before it is synchronized (per-camera
  // work: tracking, recording). Must be thread-safe across cameras. May be empty.
  std::function<void(const Frame&)> on_frame;
  // When false, frames only go to on_frame and NextInstant() yields nothing.
  bool synchronize = true;
  // Reopens a failed camera (called on its grab thread with the camera id, after the old source
  // was stopped and destroyed); the group configures and starts the new source. Empty: a failed
  // camera stays failed.
  std::function<StatusOr<std::unique_ptr<FrameSource>>(const std::string& camera_id)> reopen;
  std::chrono::milliseconds reopen_backoff{500};
  std::chrono::milliseconds reopen_max_backoff{10000};

  Status Check() const;
};

struct CameraStatus {
  enum class State { kIdle, kRunning, kFailed, kEnded };
  std::string camera_id;
  State state = State::kIdle;
  CaptureStats source;      // The source's own counters (drops, incomplete, timeouts).
  CameraSyncStats sync;     // Grouping counters (missed instants, skipped frames).
  uint64_t bad_frames = 0;  // NextFrame() errors other than timeouts, grabbing continued.
  uint64_t triggers_sent = 0;
  uint64_t trigger_failures = 0;
  double frame_rate_hz = 0;  // Measured from the timestamps of the last frames.
  std::string last_error;    // The latest error message, "" if none.
  // Camera loss (with CaptureGroupOptions::reopen): CLOCK_REALTIME ns since when it is lost
  // (0 while running), failed reopen attempts since then, and successful reopens in all.
  int64_t lost_since_unix_ns = 0;
  uint64_t reopen_attempts = 0;
  uint64_t reopens = 0;
};
const char* CameraStateName(CameraStatus::State state);

class CaptureGroup {
 public:
  using Instant = SyncedInstant<Frame>;

  explicit CaptureGroup(CaptureGroupOptions options);
  ~CaptureGroup();
  CaptureGroup(const CaptureGroup&) = delete;
  CaptureGroup& operator=(const CaptureGroup&) = delete;

  // Configures `source` with `config` and adds it (before Start()). Errors name the camera: a
  // configuration the camera refuses, a camera id already in the group.
  Status AddCamera(std::unique_ptr<FrameSource> source, const StreamConfig& config);
  // Starts every source and its grab thread (and the trigger thread). When a source cannot start,
  // the ones already started are stopped and the error (naming the camera) returned.
  Status Start();
  // The next synchronized instant, waiting at most `timeout`: kDeadlineExceeded when none came,
  // kOutOfRange once every camera has ended or failed and every instant was taken (the message
  // says which cameras failed and why).
  StatusOr<Instant> NextInstant(std::chrono::milliseconds timeout);
  // Triggers every running software-trigger camera at once: each camera has a trigger thread,
  // and all of them are released together, so the skew between cameras is one command's latency
  // rather than the sum of all. Returns when every camera has answered; errors of single cameras
  // are counted in their status and the first one is returned.
  Status TriggerAll();
  // Stops the threads and the sources; the instants still queued stay available. Idempotent.
  Status Stop();

  // Thread-safe snapshots.
  std::vector<CameraStatus> CameraStatuses() const;
  SyncStats sync_stats() const;
  uint64_t instants_overflowed() const;
  std::vector<std::string> camera_ids() const;
  bool running() const { return running_; }

 private:
  struct Camera;
  void GrabLoop(Camera* camera);
  void TriggerWorker(Camera* camera);
  void TriggerLoop();
  void PublishReadyLocked(std::vector<Instant> instants);
  void FinishCamera(Camera* camera, CameraStatus::State state, const std::string& error);
  // After a failure with `reopen`: retries with backoff until the camera is back (true) or the
  // group stops (false).
  bool Reopen(Camera* camera, const std::string& error);
  Status OpenAgain(Camera* camera);

  CaptureGroupOptions options_;
  std::vector<std::unique_ptr<Camera>> cameras_;
  std::unique_ptr<Synchronizer<Frame>> sync_;
  mutable std::mutex mutex_;  // sync_, ready_, camera states.
  std::condition_variable ready_cv_;
  std::deque<Instant> ready_;
  uint64_t overflowed_ = 0;
  int active_cameras_ = 0;
  std::atomic<bool> running_{false};
  std::atomic<bool> stopping_{false};
  std::thread trigger_thread_;
  std::mutex trigger_mutex_;
  std::condition_variable trigger_cv_;
  // The trigger broadcast: workers wait for a new generation, TriggerAll() for all of them.
  std::mutex trigger_all_mutex_;
  std::mutex pulse_mutex_;
  std::condition_variable pulse_cv_;
  std::condition_variable pulse_done_cv_;
  uint64_t pulse_generation_ = 0;
  int pulse_pending_ = 0;
  int num_trigger_workers_ = 0;
  Status pulse_first_error_;
};

}  // namespace plumb
