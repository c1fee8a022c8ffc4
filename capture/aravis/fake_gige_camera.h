// SPDX-License-Identifier: Apache-2.0
// A GigE Vision camera emulated in-process by Aravis (ArvGvFakeCamera): it answers GVCP on
// <address>:3956 and streams real GVSP packets to whoever controls it, each frame painted by a
// callback (a test pattern, or the synthetic renderer's view of a room). It is how plumb's tests,
// benchmarks and demos exercise the Aravis backend over the real protocol without hardware.
#pragma once

#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <mutex>
#include <string>
#include <thread>

#include "solver/frame.h"
#include "solver/status.h"

// Aravis's own declaration of its fake camera (arvgvfakecamera.h), repeated so that this header
// needs no GLib include; the tag must be Aravis's.
typedef struct _ArvGvFakeCamera ArvGvFakeCamera;  // NOLINT(bugprone-reserved-identifier)

namespace plumb {

struct FakeGigeCameraOptions {
  std::string address = "127.0.0.1";  // IPv4 address of a local interface to serve on.
  std::string serial = "PLUMB0";      // Serial number (< 16 characters).
  double lost_packet_ratio = 0.0;     // Probability of not sending each GVSP packet.
  Status Check() const;
};

// Paints one frame into `data` (rows of `stride_bytes`), in the format the client selected. Called
// on the fake camera's thread; `frame_id` is the camera's frame counter, `timestamp_ns` its clock.
using FakeFramePainter =
    std::function<void(uint64_t frame_id, int64_t timestamp_ns, uint8_t* data, int width,
                       int height, int stride_bytes, PixelFormat format)>;

class FakeGigeCamera {
 public:
  // kUnavailable when the address cannot be served (not on a local interface, port taken).
  static StatusOr<std::unique_ptr<FakeGigeCamera>> Create(const FakeGigeCameraOptions& options);
  ~FakeGigeCamera();
  FakeGigeCamera(const FakeGigeCamera&) = delete;
  FakeGigeCamera& operator=(const FakeGigeCamera&) = delete;

  // Thread-safe; nullptr restores a diagonal ramp that moves with the frame id.
  void SetPainter(FakeFramePainter painter);
  // Starts pulsing the emulated trigger line Line0 at `hz` (0 stops it). Aravis' emulator only
  // knows free-run and software trigger, so each pulse of a camera set to TriggerMode=On,
  // TriggerSource=Line0 is delivered as a software trigger (the source register reads Software
  // for the microseconds until the emulator takes the frame). The emulator looks for triggers
  // every millisecond once it has sent a first frame (every 100 ms before that: the first
  // triggered frame of a stream comes late).
  void SetTriggerFrequency(double hz);
  void SetLostPacketRatio(double ratio);
  // The camera vanishes from the network: no more GVCP answers, no more frames.
  void Disconnect();
  bool connected() const { return camera_ != nullptr; }

  const std::string& address() const { return options_.address; }
  const std::string& serial() const { return options_.serial; }
  // The id Aravis lists for it.
  std::string device_id() const { return "Aravis-Fake-" + options_.serial; }
  uint64_t frames_painted() const { return frames_painted_.load(); }
  // Line0 pulses the emulator took as triggers.
  uint64_t trigger_pulses() const { return trigger_pulses_.load(); }

 private:
  explicit FakeGigeCamera(FakeGigeCameraOptions options) : options_(std::move(options)) {}
  friend struct FakeGigeCameraFill;  // The Aravis fill-pattern callback.

  FakeGigeCameraOptions options_;
  ArvGvFakeCamera* camera_ = nullptr;
  std::mutex painter_mutex_;
  FakeFramePainter painter_;
  std::atomic<uint64_t> frames_painted_{0};
  std::thread line_thread_;
  std::atomic<bool> line_stop_{false};
  std::atomic<int64_t> line_period_ns_{0};
  std::atomic<uint64_t> trigger_pulses_{0};
};

// Moves this process's networking (the calling thread and the threads it starts afterwards) into
// a new private network namespace with `lo` up and 127.0.0.2 .. 127.0.0.(1 + extra_addresses) on
// it, so fake cameras and their clients talk over loopback and nothing leaves the machine. Uses
// CLONE_NEWNET as root, else a user namespace (which must be called while single-threaded).
// Idempotent per process. kFailedPrecondition with the reason when the kernel refuses.
Status EnterPrivateLoopbackNetwork(int extra_addresses);

}  // namespace plumb
