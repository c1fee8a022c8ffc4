// SPDX-License-Identifier: Apache-2.0
// The capture interface: a Backend enumerates and opens cameras; a FrameSource is one opened
// camera that is configured, started, polled for frames and stopped. Every backend (synthetic,
// file, V4L2, libcamera, Aravis) implements it and registers itself by name.
#pragma once

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "solver/frame.h"
#include "solver/status.h"

namespace plumb {

enum class TriggerMode {
  kFreeRun,   // The camera runs at its frame rate.
  kSoftware,  // A frame per SoftwareTrigger() call (broadcast to all cameras for sync).
  kHardware,  // A frame per edge on a trigger line (StreamConfig::trigger_source).
};
const char* TriggerModeName(TriggerMode mode);
StatusOr<TriggerMode> ParseTriggerMode(const std::string& name);  // free_run|software|hardware

// How the sensor exposes its rows: all at once, or one after another (each row's exposure later
// than the previous one's by the line delay).
enum class ShutterKind {
  kUnknown,
  kGlobal,
  kRolling,
};
const char* ShutterKindName(ShutterKind kind);                    // unknown | global | rolling
StatusOr<ShutterKind> ParseShutterKind(const std::string& name);  // global | rolling

// The mid-exposure time of a frame whose stamp marks the start (`stamp_at_start`) or the end of
// its exposure, with the exposure time (<= 0: unknown, the stamp is returned as it is).
int64_t MidExposureNs(int64_t stamp_ns, bool stamp_at_start, int64_t exposure_ns);

// What to ask of a camera. Zero / empty fields keep the device's default.
struct StreamConfig {
  std::string pixel_format;  // A name ParsePixelFormat() accepts, or "" for the default.
  int width = 0;             // ROI size, pixels.
  int height = 0;
  int offset_x = 0;  // ROI offset, pixels.
  int offset_y = 0;
  double frame_rate_hz = 0;  // Requested rate.
  double exposure_us = 0;    // Exposure time, microseconds; 0 = auto/default.
  double gain_db = -1;       // Analogue gain; < 0 = default.
  TriggerMode trigger = TriggerMode::kFreeRun;
  std::string trigger_source = "Line1";        // For kHardware.
  int buffer_count = 8;                        // Driver buffers in the pool.
  std::map<std::string, std::string> options;  // Backend-specific keys (documented there).
};

struct DeviceInfo {
  std::string backend;  // Registry name of the backend.
  std::string id;       // What Backend::Open() takes (index, serial, IP, path, ...).
  std::string model;
  std::string serial;
  std::string address;  // Bus / IP address / device node, when meaningful.
  // The sensor's shutter as far as the backend knows it: Aravis reads GenICam SensorShutterMode
  // where the camera has it; V4L2 and libcamera report rolling (what their sensors nearly all
  // are) unless StreamConfig::options["shutter"] says global or rolling (the user's setting wins).
  ShutterKind shutter = ShutterKind::kUnknown;
};

// Counters of one source since Start(). Drops are frames the camera produced but plumb never
// received (sequence gaps, buffer underruns); incomplete are frames received damaged.
struct CaptureStats {
  uint64_t frames_delivered = 0;
  uint64_t frames_dropped = 0;
  uint64_t frames_incomplete = 0;
  uint64_t timeouts = 0;
  uint64_t last_sequence = 0;
  int64_t last_timestamp_ns = -1;
};

// One opened camera. Configure/Start/NextFrame/Stop are called from one thread (the camera's
// grab thread); SoftwareTrigger() and stats() may be called from any thread.
class FrameSource {
 public:
  virtual ~FrameSource() = default;

  virtual const DeviceInfo& info() const = 0;
  // Applies a configuration; only between open and Start() or after Stop(). Refuses what the
  // device does not offer (kInvalidArgument / kUnimplemented naming the camera and the value).
  virtual Status Configure(const StreamConfig& config) = 0;
  virtual Status Start() = 0;
  // The next frame, waiting at most `timeout`. kDeadlineExceeded when no frame came in time,
  // kUnavailable when the device has gone (unplugged, stopped answering), kOutOfRange at the end
  // of a recording. Any other error (kInvalidArgument, kIoError) concerns one bad frame (a buffer
  // with the wrong size, an undecodable image): it names the camera, the frame is counted in
  // stats() and the source goes on; call NextFrame() again.
  virtual StatusOr<Frame> NextFrame(std::chrono::milliseconds timeout) = 0;
  virtual Status Stop() = 0;

  virtual bool SupportsSoftwareTrigger() const { return false; }
  virtual Status SoftwareTrigger() {
    return Unimplemented("camera '" + info().id + "' has no software trigger");
  }
  virtual CaptureStats stats() const = 0;
};

// A family of cameras (a driver API). Created by name from the registry; lives as long as any
// source it opened.
class Backend {
 public:
  virtual ~Backend() = default;
  virtual std::string name() const = 0;
  // Backend-wide options (e.g. the synthetic room file); before Enumerate()/Open().
  virtual Status Initialize(const std::map<std::string, std::string>& options) {
    return Status::Ok();
  }
  virtual StatusOr<std::vector<DeviceInfo>> Enumerate() = 0;
  virtual StatusOr<std::unique_ptr<FrameSource>> Open(const std::string& device_id) = 0;
};

// The backends compiled into this build, by name. Thread-safe.
class BackendRegistry {
 public:
  using Factory = std::function<std::unique_ptr<Backend>()>;

  // The registry holding every backend enabled at build time (see capture/CMakeLists.txt).
  static BackendRegistry& Global();

  BackendRegistry();

  // False when the name is taken.
  bool Register(const std::string& name, Factory factory);
  // kNotFound listing the available names when `name` is unknown.
  StatusOr<std::unique_ptr<Backend>> Create(const std::string& name) const;
  std::vector<std::string> Names() const;

 private:
  struct Impl;
  std::shared_ptr<Impl> impl_;
};

}  // namespace plumb

// In a backend's .cc: PLUMB_REGISTER_BACKEND(synthetic, SyntheticBackend) defines the function
// that the build's generated backend list calls at first use of BackendRegistry::Global()
// (explicit calls survive static linking, which drops unreferenced self-registering objects).
#define PLUMB_REGISTER_BACKEND(name, Class)                                                    \
  namespace plumb {                                                                            \
  void RegisterBackend_##name(BackendRegistry& registry) {                                     \
    registry.Register(#name,                                                                   \
                      []() -> std::unique_ptr<Backend> { return std::make_unique<Class>(); }); \
  }                                                                                            \
  }
