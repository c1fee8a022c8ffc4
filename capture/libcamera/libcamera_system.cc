// SPDX-License-Identifier: Apache-2.0
// The real side of the libcamera seam: CameraManager, Camera, FrameBufferAllocator, Request.
#include <libcamera/camera_manager.h>
#include <libcamera/control_ids.h>
#include <libcamera/framebuffer.h>
#include <libcamera/framebuffer_allocator.h>
#include <libcamera/property_ids.h>
#include <libcamera/request.h>

#include <cerrno>
#include <map>
#include <mutex>

#include "capture/libcamera/libcamera_seam.h"

namespace plumb {
namespace {

using libcamera::CameraConfiguration;

libcamera::ControlList ToControlList(const LcControls& c) {
  libcamera::ControlList list(libcamera::controls::controls);
  if (c.frame_duration_us) {
    const int64_t limits[2] = {(*c.frame_duration_us)[0], (*c.frame_duration_us)[1]};
    list.set(libcamera::controls::FrameDurationLimits, libcamera::Span<const int64_t, 2>(limits));
  }
  if (c.exposure_us) {
    list.set(libcamera::controls::AeEnable, false);
    list.set(libcamera::controls::ExposureTime, *c.exposure_us);
  }
  if (c.analogue_gain) list.set(libcamera::controls::AnalogueGain, *c.analogue_gain);
  return list;
}

class SystemCamera : public LcCamera {
 public:
  explicit SystemCamera(std::shared_ptr<libcamera::Camera> camera) : camera_(std::move(camera)) {
    camera_->requestCompleted.connect(this, &SystemCamera::OnRequestCompleted);
    camera_->disconnected.connect(this, &SystemCamera::OnDisconnected);
  }
  ~SystemCamera() override {
    camera_->requestCompleted.disconnect(this);
    camera_->disconnected.disconnect(this);
    if (acquired_) {
      camera_->stop();
      requests_.clear();
      allocator_.reset();
      camera_->release();
    }
  }

  std::string Id() const override { return camera_->id(); }
  std::string Model() const override {
    const auto model = camera_->properties().get(libcamera::properties::Model);
    return model ? *model : std::string();
  }
  int Acquire() override {
    const int r = camera_->acquire();
    if (r == 0) acquired_ = true;
    return r;
  }
  int Release() override {
    const int r = camera_->release();
    if (r == 0) acquired_ = false;
    return r;
  }
  LcControlLimits ControlLimits() const override {
    LcControlLimits limits;
    const libcamera::ControlInfoMap& info = camera_->controls();
    auto it = info.find(&libcamera::controls::FrameDurationLimits);
    if (it != info.end()) {
      limits.frame_duration_us =
          std::array<int64_t, 2>{it->second.min().get<int64_t>(), it->second.max().get<int64_t>()};
    }
    it = info.find(&libcamera::controls::ExposureTime);
    if (it != info.end()) {
      limits.exposure_us =
          std::array<int32_t, 2>{it->second.min().get<int32_t>(), it->second.max().get<int32_t>()};
    }
    it = info.find(&libcamera::controls::AnalogueGain);
    if (it != info.end()) {
      limits.analogue_gain =
          std::array<float, 2>{it->second.min().get<float>(), it->second.max().get<float>()};
    }
    return limits;
  }
  std::optional<LcStreamConfig> GenerateConfiguration(libcamera::StreamRole role) override {
    config_ = camera_->generateConfiguration({role});
    if (config_ == nullptr || config_->size() != 1) return std::nullopt;
    return FromStream(config_->at(0));
  }
  CameraConfiguration::Status Validate(LcStreamConfig* c) override {
    if (config_ == nullptr) return CameraConfiguration::Invalid;
    libcamera::StreamConfiguration& s = config_->at(0);
    s.pixelFormat = c->pixel_format;
    s.size = c->size;
    if (c->buffer_count > 0) s.bufferCount = c->buffer_count;
    const CameraConfiguration::Status status = config_->validate();
    *c = FromStream(s);
    return status;
  }
  int Configure() override {
    if (config_ == nullptr) return -EINVAL;
    return camera_->configure(config_.get());
  }
  int AllocateBuffers() override {
    if (config_ == nullptr) return -EINVAL;
    stream_ = config_->at(0).stream();
    allocator_ = std::make_unique<libcamera::FrameBufferAllocator>(camera_);
    const int n = allocator_->allocate(stream_);
    if (n < 0) return n;
    requests_.clear();
    for (int i = 0; i < n; ++i) {
      std::unique_ptr<libcamera::Request> request = camera_->createRequest(i);
      if (request == nullptr) return -ENOMEM;
      const int r = request->addBuffer(stream_, allocator_->buffers(stream_)[i].get());
      if (r < 0) return r;
      requests_.push_back(std::move(request));
    }
    return n;
  }
  std::vector<LcPlane> BufferPlanes(unsigned int index) const override {
    std::vector<LcPlane> planes;
    if (allocator_ == nullptr || index >= allocator_->buffers(stream_).size()) return planes;
    for (const libcamera::FrameBuffer::Plane& p : allocator_->buffers(stream_)[index]->planes()) {
      planes.push_back(LcPlane{p.fd.get(), p.offset, p.length});
    }
    return planes;
  }
  void FreeBuffers() override {
    requests_.clear();
    if (allocator_ != nullptr && stream_ != nullptr) allocator_->free(stream_);
    allocator_.reset();
  }
  int Start(const LcControls& controls) override {
    const libcamera::ControlList list = ToControlList(controls);
    return camera_->start(&list);
  }
  int QueueRequest(unsigned int index, const LcControls& controls) override {
    if (index >= requests_.size()) return -EINVAL;
    libcamera::Request* request = requests_[index].get();
    if (request->status() != libcamera::Request::RequestPending) {
      request->reuse(libcamera::Request::ReuseBuffers);
    }
    const libcamera::ControlList list = ToControlList(controls);
    request->controls().merge(list);
    return camera_->queueRequest(request);
  }
  int Stop() override { return camera_->stop(); }
  void SetRequestCompletedHandler(std::function<void(const LcCompletedRequest&)> h) override {
    std::lock_guard<std::mutex> lock(mutex_);
    on_completed_ = std::move(h);
  }
  void SetDisconnectedHandler(std::function<void()> handler) override {
    std::lock_guard<std::mutex> lock(mutex_);
    on_disconnected_ = std::move(handler);
  }

 private:
  static LcStreamConfig FromStream(const libcamera::StreamConfiguration& s) {
    LcStreamConfig c;
    c.pixel_format = s.pixelFormat;
    c.size = s.size;
    c.stride = s.stride;
    c.frame_size = s.frameSize;
    c.buffer_count = s.bufferCount;
    c.formats = s.formats().pixelformats();
    return c;
  }
  void OnRequestCompleted(libcamera::Request* request) {
    LcCompletedRequest done;
    done.cookie = request->cookie();
    done.cancelled = request->status() == libcamera::Request::RequestCancelled;
    const auto& buffers = request->buffers();
    if (!buffers.empty()) {
      const libcamera::FrameMetadata& m = buffers.begin()->second->metadata();
      done.frame_status = m.status == libcamera::FrameMetadata::FrameSuccess
                              ? LcCompletedRequest::FrameStatus::kSuccess
                              : (m.status == libcamera::FrameMetadata::FrameCancelled
                                     ? LcCompletedRequest::FrameStatus::kCancelled
                                     : LcCompletedRequest::FrameStatus::kError);
      done.sequence = m.sequence;
      done.buffer_timestamp_ns = m.timestamp;
      for (const libcamera::FrameMetadata::Plane& p : m.planes()) {
        done.bytesused.push_back(p.bytesused);
      }
    }
    const auto ts = request->metadata().get(libcamera::controls::SensorTimestamp);
    if (ts) done.sensor_timestamp_ns = *ts;
    const auto exposure = request->metadata().get(libcamera::controls::ExposureTime);
    if (exposure) done.exposure_us = *exposure;
    std::function<void(const LcCompletedRequest&)> handler;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      handler = on_completed_;
    }
    if (handler) handler(done);
  }
  void OnDisconnected() {
    std::function<void()> handler;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      handler = on_disconnected_;
    }
    if (handler) handler();
  }

  std::shared_ptr<libcamera::Camera> camera_;
  std::unique_ptr<CameraConfiguration> config_;
  std::unique_ptr<libcamera::FrameBufferAllocator> allocator_;
  libcamera::Stream* stream_ = nullptr;
  std::vector<std::unique_ptr<libcamera::Request>> requests_;
  bool acquired_ = false;
  std::mutex mutex_;
  std::function<void(const LcCompletedRequest&)> on_completed_;
  std::function<void()> on_disconnected_;
};

class SystemManager : public LcManager {
 public:
  int Start() override {
    std::lock_guard<std::mutex> lock(mutex_);
    if (started_) return 0;
    manager_ = std::make_unique<libcamera::CameraManager>();
    const int r = manager_->start();
    if (r == 0) started_ = true;
    return r;
  }
  std::vector<std::shared_ptr<LcCamera>> Cameras() override {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<std::shared_ptr<LcCamera>> out;
    if (!started_) return out;
    for (const std::shared_ptr<libcamera::Camera>& c : manager_->cameras()) {
      auto it = wrappers_.find(c->id());
      if (it == wrappers_.end() || it->second.expired()) {
        auto wrapper = std::make_shared<SystemCamera>(c);
        wrappers_[c->id()] = wrapper;
        out.push_back(wrapper);
      } else {
        out.push_back(it->second.lock());
      }
    }
    return out;
  }

 private:
  std::mutex mutex_;
  bool started_ = false;
  std::unique_ptr<libcamera::CameraManager> manager_;
  std::map<std::string, std::weak_ptr<LcCamera>> wrappers_;
};

}  // namespace

std::shared_ptr<LcManager> SystemLibcameraManager() {
  // One CameraManager per process, never destroyed: cameras may outlive main's statics.
  static auto* manager = new std::shared_ptr<LcManager>(std::make_shared<SystemManager>());
  return *manager;
}

}  // namespace plumb
