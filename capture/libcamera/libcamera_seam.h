// SPDX-License-Identifier: Apache-2.0
// The seam between the libcamera backend and libcamera 0.0.3: the CameraManager and Camera calls
// the backend makes, one to one, behind interfaces. SystemLibcameraManager() wraps the real
// libcamera objects; tests use FakeLibcameraManager (fake_libcamera.h), which keeps libcamera's
// rules (exclusive acquire, validate() adjusting what the camera cannot do, requests completing on
// another thread, stop() cancelling the pending ones, disconnection). Return codes are libcamera's
// (0 or -errno).
#pragma once

#include <libcamera/camera.h>
#include <libcamera/geometry.h>
#include <libcamera/pixel_format.h>
#include <libcamera/stream.h>

#include <array>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>
#include <vector>

namespace plumb {

// One stream's configuration, as libcamera's StreamConfiguration.
struct LcStreamConfig {
  libcamera::PixelFormat pixel_format;
  libcamera::Size size;
  unsigned int stride = 0;
  unsigned int frame_size = 0;
  unsigned int buffer_count = 0;
  std::vector<libcamera::PixelFormat> formats;  // What the stream offers (StreamFormats).
};

// The ranges of the controls the backend sets (ControlInfoMap entries), when the camera has them.
struct LcControlLimits {
  std::optional<std::array<int64_t, 2>> frame_duration_us;  // FrameDurationLimits min, max.
  std::optional<std::array<int32_t, 2>> exposure_us;        // ExposureTime.
  std::optional<std::array<float, 2>> analogue_gain;        // AnalogueGain (linear).
};

// Controls for Camera::start() and for each request.
struct LcControls {
  std::optional<std::array<int64_t, 2>> frame_duration_us;
  std::optional<int32_t> exposure_us;  // With AeEnable = false.
  std::optional<float> analogue_gain;
};

struct LcPlane {
  int fd = -1;
  unsigned int offset = 0;
  unsigned int length = 0;
};

// What the requestCompleted signal carries that the backend reads.
struct LcCompletedRequest {
  uint64_t cookie = 0;     // The buffer index the request was queued with.
  bool cancelled = false;  // Request::RequestCancelled.
  enum class FrameStatus { kSuccess, kError, kCancelled } frame_status = FrameStatus::kSuccess;
  unsigned int sequence = 0;
  uint64_t buffer_timestamp_ns = 0;            // FrameMetadata::timestamp.
  std::optional<int64_t> sensor_timestamp_ns;  // controls::SensorTimestamp in the metadata.
  std::optional<int32_t> exposure_us;          // controls::ExposureTime in the metadata.
  std::vector<unsigned int> bytesused;         // Per plane.
};

// One libcamera::Camera. Calls come from the owning source's thread; the completion and
// disconnection callbacks run on libcamera's thread.
class LcCamera {
 public:
  virtual ~LcCamera() = default;
  virtual std::string Id() const = 0;
  virtual std::string Model() const = 0;  // properties::Model, or "" when absent.
  virtual int Acquire() = 0;
  virtual int Release() = 0;
  virtual LcControlLimits ControlLimits() const = 0;
  // generateConfiguration({role}) for one stream; nullopt when the role is not supported.
  virtual std::optional<LcStreamConfig> GenerateConfiguration(libcamera::StreamRole role) = 0;
  // Applies the fields of `config` to the generated configuration and validates it; `config`
  // receives what validate() made of it.
  virtual libcamera::CameraConfiguration::Status Validate(LcStreamConfig* config) = 0;
  virtual int Configure() = 0;  // Camera::configure() with the validated configuration.
  // FrameBufferAllocator::allocate() for the stream: the number of buffers, or -errno.
  virtual int AllocateBuffers() = 0;
  virtual std::vector<LcPlane> BufferPlanes(unsigned int index) const = 0;
  virtual void FreeBuffers() = 0;
  virtual int Start(const LcControls& controls) = 0;
  // Queues (or requeues) the request of buffer `index`, with `controls` for that frame.
  virtual int QueueRequest(unsigned int index, const LcControls& controls) = 0;
  virtual int Stop() = 0;  // Pending requests complete as cancelled before it returns.
  virtual void SetRequestCompletedHandler(std::function<void(const LcCompletedRequest&)> h) = 0;
  virtual void SetDisconnectedHandler(std::function<void()> handler) = 0;
};

class LcManager {
 public:
  virtual ~LcManager() = default;
  virtual int Start() = 0;  // Idempotent.
  virtual std::vector<std::shared_ptr<LcCamera>> Cameras() = 0;
};

// The process's libcamera CameraManager (libcamera allows one), started on first use.
std::shared_ptr<LcManager> SystemLibcameraManager();

}  // namespace plumb
