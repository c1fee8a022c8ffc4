// SPDX-License-Identifier: Apache-2.0
// The `synthetic` capture backend: the cameras of a simulated room (room_config.h) behind the
// capture interface, rendering each frame (renderer.h) of one shared string motion, so that the
// frames of all cameras of one instant show the same moment (modulo the room's clock offsets).
//
// Backend::Initialize() options (all optional):
//   room         path of a room YAML, or "default" (the embedded 8-camera room)
//   seed         integer; replaces the room's seed (motion, timing, noise, rendering)
//   realtime     "true": frames are paced at the frame rate and stamped with the wall clock
//                (CLOCK_REALTIME from Initialize() on); "false" (default): as fast as asked,
//                stamped on the simulated clock from the room's sampling.start_time_ns
//   frames       per camera, after which NextFrame() answers kOutOfRange (0 = unlimited)
//   pixel_format default format of every camera (a ParsePixelFormat() name)
//   prerender_frames  N >= 0 (0 = off, the default): each camera renders the images of its
//                frames 0..N-1 once (lazily, the first time each is needed) and then delivers
//                them cyclically: frame k carries the image (and last_truth() pose and beads) of
//                frame k mod N, while its sequence number, timestamps, drops and pacing continue
//                normally. This takes the renderer's cost (~2 ms of CPU per 1280x1024 frame) out
//                of throughput benchmarks, as a real camera delivers frames for free. The string
//                motion jumps back at every loop (a tracker sees a discontinuity every N frames);
//                the scene and its ground truth (the observation generator) are unchanged. The
//                cache is bounded: N x cameras x image bytes must stay within 2 GiB
//                (kMaxPrerenderBytes), checked at Initialize() for the default format and at
//                Configure() for a camera's format.
//   fault_file   path of a file listing camera ids (whitespace-separated) that are unplugged
//                now: a listed camera's NextFrame() answers kUnavailable and Open() refuses it,
//                until its id leaves the file (read at most every 100 ms; no file = none). Tests,
//                tools/kill_test.sh and the flapping benchmark pull cameras out this way. A line
//                `bump <id> <yaw_deg|pitch_deg|roll_deg> <angle> [...]` turns that camera about
//                its own centre (yaw about its y axis, pitch x, roll z; applied in that order)
//                while the line is there: its frames are rendered from the turned pose (a bumped
//                camera, for the pose watch). A malformed bump line is ignored with a warning.
//
// Frame k of a free-running camera is exposed at k / frame_rate_hz + offset (+ jitter) on the
// shared clock and carries sequence k, so all cameras give the same sequence number to the same
// instant; dropped frames leave gaps. A room with free-running clocks (cameras.timing: phase
// random, latency_spread_ms, own_counters; room_config.h) gives each camera its own phase, stamp
// latency and counter start (sequence = counter start + k): then only the timestamps relate the
// cameras' frames. In realtime mode a consumer slower than the camera loses
// the frames that no longer fit in `buffer_count` buffers (counted as drops). In software-trigger
// mode each SoftwareTrigger() exposes one frame at the trigger time (realtime) or at
// n / frame_rate_hz for the n-th trigger (simulated clock): trigger every camera once per instant.
#pragma once

#include <Eigen/Geometry>
#include <chrono>
#include <condition_variable>
#include <cstdint>
#include <deque>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "capture/frame_source.h"
#include "capture/synthetic/renderer.h"
#include "capture/synthetic/room_config.h"
#include "solver/simulation/scene.h"

namespace plumb::synthetic {

// Upper bound of the prerendered images of one backend (prerender_frames x cameras x image
// bytes).
inline constexpr uint64_t kMaxPrerenderBytes = uint64_t{2} << 30;

// What one backend instance shares between its sources: the room, the scene and the clock.
class SyntheticWorld {
 public:
  static StatusOr<std::shared_ptr<SyntheticWorld>> Create(SyntheticRoom room, bool realtime,
                                                          uint64_t max_frames,
                                                          std::optional<PixelFormat> format,
                                                          uint64_t prerender_frames = 0);

  const SyntheticRoom& room() const { return room_; }
  const sim::SimulatedScene& scene() const { return scene_; }
  // Each camera's latency (already in the scene's timestamp_bias_ns) and counter start.
  const std::vector<CameraClock>& clocks() const { return clocks_; }
  bool realtime() const { return realtime_; }
  uint64_t max_frames() const { return max_frames_; }
  PixelFormat default_format() const { return default_format_; }
  // Length of the cyclic image loop of every camera (0 = every frame rendered).
  uint64_t prerender_frames() const { return prerender_frames_; }
  // CLOCK_REALTIME ns of scene time 0.
  int64_t epoch_ns() const { return epoch_ns_; }
  // Scene time now (realtime mode), seconds.
  double SceneTimeNow() const;

  // Opened-camera bookkeeping (a camera opens once at a time).
  bool Claim(int camera);
  void Release(int camera);
  // The fault file (option fault_file; "" = none) and whether it lists `camera_id` now.
  void SetFaultFile(std::string path) { fault_file_ = std::move(path); }
  const std::string& fault_file() const { return fault_file_; }
  bool Unplugged(const std::string& camera_id);
  // The turn of `camera_id` by the fault file's bump line now (identity without one), to apply
  // as turned_cam_from_world = bump * cam_from_world.
  Eigen::Quaterniond Bump(const std::string& camera_id);

 private:
  SyntheticRoom room_;
  sim::SimulatedScene scene_;
  std::vector<CameraClock> clocks_;
  bool realtime_ = false;
  uint64_t max_frames_ = 0;
  PixelFormat default_format_ = PixelFormat::kMono8;
  uint64_t prerender_frames_ = 0;
  int64_t epoch_ns_ = 0;
  std::mutex mutex_;
  std::set<int> open_;
  std::string fault_file_;
  std::set<std::string> unplugged_;  // Under mutex_: the fault file's ids at the last read.
  std::map<std::string, Eigen::Quaterniond> bumps_;  // Under mutex_: its bump lines.
  std::set<std::string> warned_;                     // Under mutex_: malformed lines told.
  void ReadFaultsLocked();
  std::chrono::steady_clock::time_point fault_read_;
};

// The ground truth of the last frame a source delivered. With prerender_frames = N, sequence is
// the delivered frame's, capture_time_s, pose and beads those of the image shown (frame k mod N).
struct FrameTruth {
  uint64_t sequence = 0;
  double capture_time_s = 0.0;  // Scene time of the exposure centre.
  sim::StringPose pose;
  std::vector<sim::BeadProjection> beads;
};

class SyntheticFrameSource : public FrameSource {
 public:
  SyntheticFrameSource(std::shared_ptr<SyntheticWorld> world, int camera);
  ~SyntheticFrameSource() override;

  const DeviceInfo& info() const override { return info_; }
  Status Configure(const StreamConfig& config) override;
  Status Start() override;
  StatusOr<Frame> NextFrame(std::chrono::milliseconds timeout) override;
  Status Stop() override;
  bool SupportsSoftwareTrigger() const override { return true; }
  Status SoftwareTrigger() override;
  CaptureStats stats() const override;

  // The truth behind the last delivered frame (same thread as NextFrame()).
  const FrameTruth& last_truth() const { return last_truth_; }
  const sim::SimCamera& camera() const;

 private:
  Status MakeRenderer();
  // Scene-clock exposure time (ns since scene start) of frame/trigger `index` at nominal t;
  // false when that frame is dropped.
  bool Timing(uint64_t index, int64_t nominal_ns, int64_t* capture_ns, int64_t* stamp_ns) const;
  Frame RenderFrame(uint64_t sequence, int64_t capture_ns, int64_t stamp_ns);
  // prerender_frames > 0: the image of frame `sequence` mod N (rendered on first use) with this
  // frame's sequence number and timestamps.
  Frame LoopFrame(uint64_t sequence, int64_t capture_ns, int64_t stamp_ns);

  // One image of the prerendered loop with the truth behind it.
  struct LoopImage {
    bool ready = false;
    Frame frame;
    FrameTruth truth;
  };

  std::shared_ptr<SyntheticWorld> world_;
  int camera_ = 0;
  DeviceInfo info_;
  PixelFormat format_ = PixelFormat::kMono8;
  double frame_rate_hz_ = 30.0;
  double exposure_us_ = 3000.0;
  double gain_ = 1.0;
  TriggerMode trigger_ = TriggerMode::kFreeRun;
  int buffer_count_ = 8;
  std::unique_ptr<CameraRenderer> renderer_;
  Eigen::Quaterniond bump_ = Eigen::Quaterniond::Identity();  // The renderer's turn.
  bool started_ = false;
  uint64_t next_index_ = 0;  // Free run: the next frame index to expose.
  FrameTruth last_truth_;
  std::vector<LoopImage> loop_;  // prerender_frames slots (grab thread only); Configure() clears.

  mutable std::mutex mutex_;  // Guards the trigger queue, the counters and started_.
  std::condition_variable trigger_cv_;
  std::deque<int64_t> triggers_;  // Nominal scene times (ns) of pending software triggers.
  uint64_t trigger_count_ = 0;    // Triggers received since Start() (sequence numbers).
  uint64_t triggers_served_ = 0;
  CaptureStats stats_;
};

class SyntheticBackend : public Backend {
 public:
  std::string name() const override { return "synthetic"; }
  Status Initialize(const std::map<std::string, std::string>& options) override;
  StatusOr<std::vector<DeviceInfo>> Enumerate() override;
  StatusOr<std::unique_ptr<FrameSource>> Open(const std::string& device_id) override;

  // The world (nullptr before a successful Initialize(); Enumerate/Open initialize the default).
  std::shared_ptr<SyntheticWorld> world() const { return world_; }

 private:
  Status EnsureInitialized();
  std::shared_ptr<SyntheticWorld> world_;
};

}  // namespace plumb::synthetic
