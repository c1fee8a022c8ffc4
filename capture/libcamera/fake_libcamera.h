// SPDX-License-Identifier: Apache-2.0
// A fake libcamera camera and manager behind the seam, for tests and benchmarks of the libcamera
// backend (libcamera 0.0.3 has no virtual pipeline and this machine no camera). It keeps
// libcamera's rules: acquire() is exclusive (-EBUSY), configure() needs the camera acquired
// (-EACCES), validate() replaces an unsupported format or size and clamps the buffer count
// (Adjusted), queueRequest() needs the camera running (-EACCES), requests complete on the fake's
// own thread with sequence, timestamp, SensorTimestamp and bytesused, frames that find no queued
// request are lost (the sequence skips them), stop() completes every pending request as
// cancelled before it returns, and a disconnected camera answers -ENODEV.
#pragma once

#include <atomic>
#include <condition_variable>
#include <deque>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "capture/libcamera/libcamera_seam.h"

namespace plumb {

struct FakeLcCameraSpec {
  std::string id = "/base/soc/i2c0mux/i2c@1/fake@10";
  std::string model = "fake-sensor";
  std::vector<libcamera::PixelFormat> formats;  // Empty: YUYV, R8.
  std::vector<libcamera::Size> sizes;           // Empty: 1280x720, 640x480.
  std::vector<libcamera::StreamRole> roles = {libcamera::StreamRole::VideoRecording,
                                              libcamera::StreamRole::Viewfinder,
                                              libcamera::StreamRole::StillCapture};
  unsigned int min_buffers = 2;
  unsigned int max_buffers = 8;
  unsigned int default_buffers = 4;
  bool has_frame_duration_limits = true;
  int64_t min_frame_duration_us = 8333;  // 120 Hz.
  int64_t max_frame_duration_us = 1000000;
  int64_t default_frame_duration_us = 33333;
  bool has_exposure = true;  // ExposureTime 100..100000 us, AnalogueGain 1..16.
  // The exposure the metadata reports (ExposureTime) while no request sets one (auto exposure).
  int32_t auto_exposure_us = 10000;
  bool sensor_timestamp = true;
  // Requests complete at the frame duration of the wall clock; otherwise as soon as queued.
  bool paced = true;
};

// Paints frame `sequence` into plane 0 (rows of `stride` bytes) in `format`.
using FakeLcPainter = std::function<void(unsigned int sequence, uint8_t* data, int width,
                                         int height, int stride, libcamera::PixelFormat format)>;

class FakeLcCamera final : public LcCamera {
 public:
  explicit FakeLcCamera(FakeLcCameraSpec spec);
  ~FakeLcCamera() override;

  std::string Id() const override { return spec_.id; }
  std::string Model() const override { return spec_.model; }
  int Acquire() override;
  int Release() override;
  LcControlLimits ControlLimits() const override;
  std::optional<LcStreamConfig> GenerateConfiguration(libcamera::StreamRole role) override;
  libcamera::CameraConfiguration::Status Validate(LcStreamConfig* config) override;
  int Configure() override;
  int AllocateBuffers() override;
  std::vector<LcPlane> BufferPlanes(unsigned int index) const override;
  void FreeBuffers() override;
  int Start(const LcControls& controls) override;
  int QueueRequest(unsigned int index, const LcControls& controls) override;
  int Stop() override;
  void SetRequestCompletedHandler(std::function<void(const LcCompletedRequest&)> h) override;
  void SetDisconnectedHandler(std::function<void()> handler) override;

  // Scripting.
  void SetPainter(FakeLcPainter painter);
  void DropFrames(int n);                   // The sensor's next n frames are lost.
  void FailNextFrame();                     // The next frame completes with FrameError.
  void ShortNextFrame(unsigned int bytes);  // The next frame reports `bytes` used.
  void Disconnect();                        // Unplugged: pending requests cancelled, -ENODEV after.
  int64_t frame_duration_us() const { return frame_duration_us_; }
  const LcControls& last_request_controls() const { return last_controls_; }
  // The SensorTimestamp the fake reported for frame `sequence` (0: none yet).
  int64_t SensorTimestampOf(unsigned int sequence) const;

 private:
  struct Buffer {
    int fd = -1;
    uint8_t* memory = nullptr;
    size_t length = 0;
  };
  void Run();
  void CancelPendingLocked(std::unique_lock<std::mutex>* lock);
  void Complete(const LcCompletedRequest& done);

  FakeLcCameraSpec spec_;
  mutable std::mutex mutex_;
  std::condition_variable cv_;
  bool acquired_ = false;
  bool configured_ = false;
  bool running_ = false;
  bool disconnected_ = false;
  bool validated_ = false;
  LcStreamConfig config_;
  std::vector<Buffer> buffers_;
  std::vector<bool> queued_flags_;
  std::deque<unsigned int> queue_;
  std::atomic<int64_t> frame_duration_us_{0};
  LcControls last_controls_;
  std::map<unsigned int, int64_t> sensor_timestamps_;  // By sequence (guarded by mutex_).
  unsigned int next_sequence_ = 0;
  int drop_next_ = 0;
  bool fail_next_ = false;
  int64_t short_next_ = -1;
  FakeLcPainter painter_;
  std::function<void(const LcCompletedRequest&)> on_completed_;
  std::function<void()> on_disconnected_;
  std::thread thread_;
};

class FakeLcManager : public LcManager {
 public:
  explicit FakeLcManager(std::vector<std::shared_ptr<FakeLcCamera>> cameras)
      : cameras_(std::move(cameras)) {}
  int Start() override {
    started_ = true;
    return 0;
  }
  std::vector<std::shared_ptr<LcCamera>> Cameras() override {
    std::vector<std::shared_ptr<LcCamera>> out;
    if (started_) out.assign(cameras_.begin(), cameras_.end());
    return out;
  }

 private:
  bool started_ = false;
  std::vector<std::shared_ptr<FakeLcCamera>> cameras_;
};

}  // namespace plumb
