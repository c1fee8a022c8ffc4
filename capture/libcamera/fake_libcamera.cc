// SPDX-License-Identifier: Apache-2.0
// The fake libcamera camera: configuration rules, memfd buffers and the completion thread.
#include "capture/libcamera/fake_libcamera.h"

#include <libcamera/formats.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>

#include "capture/device_clock.h"

namespace plumb {
namespace {

using libcamera::CameraConfiguration;

unsigned int BytesPerPixelOf(const libcamera::PixelFormat& f) {
  if (f == libcamera::formats::YUYV) return 2;
  if (f == libcamera::formats::RGB888 || f == libcamera::formats::BGR888) return 3;
  if (f == libcamera::formats::MJPEG) return 0;
  return 1;
}

void DefaultPattern(unsigned int sequence, uint8_t* data, int width, int height, int stride,
                    libcamera::PixelFormat) {
  for (int y = 0; y < height; ++y) {
    uint8_t* row = data + static_cast<size_t>(y) * stride;
    for (int x = 0; x < stride; ++x) row[x] = static_cast<uint8_t>(x + y + sequence);
  }
}

}  // namespace

FakeLcCamera::FakeLcCamera(FakeLcCameraSpec spec) : spec_(std::move(spec)) {
  if (spec_.formats.empty()) spec_.formats = {libcamera::formats::YUYV, libcamera::formats::R8};
  if (spec_.sizes.empty()) spec_.sizes = {{1280, 720}, {640, 480}};
  frame_duration_us_ = spec_.default_frame_duration_us;
}

FakeLcCamera::~FakeLcCamera() {
  Stop();
  FreeBuffers();
}

int FakeLcCamera::Acquire() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (disconnected_) return -ENODEV;
  if (acquired_) return -EBUSY;
  acquired_ = true;
  return 0;
}

int FakeLcCamera::Release() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (running_) return -EBUSY;
  acquired_ = false;
  configured_ = false;
  return 0;
}

LcControlLimits FakeLcCamera::ControlLimits() const {
  LcControlLimits l;
  if (spec_.has_frame_duration_limits) {
    l.frame_duration_us =
        std::array<int64_t, 2>{spec_.min_frame_duration_us, spec_.max_frame_duration_us};
  }
  if (spec_.has_exposure) {
    l.exposure_us = std::array<int32_t, 2>{100, 100000};
    l.analogue_gain = std::array<float, 2>{1.0f, 16.0f};
  }
  return l;
}

std::optional<LcStreamConfig> FakeLcCamera::GenerateConfiguration(libcamera::StreamRole role) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (std::find(spec_.roles.begin(), spec_.roles.end(), role) == spec_.roles.end()) {
    return std::nullopt;
  }
  LcStreamConfig c;
  c.pixel_format = spec_.formats.front();
  c.size = spec_.sizes.front();
  c.buffer_count = spec_.default_buffers;
  c.formats = spec_.formats;
  const unsigned int bpp = BytesPerPixelOf(c.pixel_format);
  c.stride = bpp * c.size.width;
  c.frame_size = bpp > 0 ? c.stride * c.size.height : c.size.width * c.size.height * 2;
  config_ = c;
  validated_ = false;
  return c;
}

CameraConfiguration::Status FakeLcCamera::Validate(LcStreamConfig* c) {
  std::lock_guard<std::mutex> lock(mutex_);
  CameraConfiguration::Status status = CameraConfiguration::Valid;
  if (std::find(spec_.formats.begin(), spec_.formats.end(), c->pixel_format) ==
      spec_.formats.end()) {
    c->pixel_format = spec_.formats.front();
    status = CameraConfiguration::Adjusted;
  }
  if (std::find(spec_.sizes.begin(), spec_.sizes.end(), c->size) == spec_.sizes.end()) {
    libcamera::Size best = spec_.sizes.front();
    int64_t best_d = INT64_MAX;
    for (const libcamera::Size& s : spec_.sizes) {
      const int64_t d = std::llabs(static_cast<int64_t>(s.width) - c->size.width) +
                        std::llabs(static_cast<int64_t>(s.height) - c->size.height);
      if (d < best_d) {
        best_d = d;
        best = s;
      }
    }
    c->size = best;
    status = CameraConfiguration::Adjusted;
  }
  const unsigned int clamped = std::clamp(c->buffer_count, spec_.min_buffers, spec_.max_buffers);
  if (clamped != c->buffer_count) {
    c->buffer_count = clamped;
    status = CameraConfiguration::Adjusted;
  }
  const unsigned int bpp = BytesPerPixelOf(c->pixel_format);
  c->stride = bpp * c->size.width;
  c->frame_size = bpp > 0 ? c->stride * c->size.height : c->size.width * c->size.height * 2;
  c->formats = spec_.formats;
  config_ = *c;
  validated_ = true;
  return status;
}

int FakeLcCamera::Configure() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (disconnected_) return -ENODEV;
  if (!acquired_) return -EACCES;
  if (running_) return -EBUSY;
  if (!validated_) return -EINVAL;
  configured_ = true;
  return 0;
}

int FakeLcCamera::AllocateBuffers() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (disconnected_) return -ENODEV;
  if (!configured_) return -EINVAL;
  if (running_) return -EBUSY;
  for (const Buffer& b : buffers_) {
    munmap(b.memory, b.length);
    close(b.fd);
  }
  buffers_.clear();
  for (unsigned int i = 0; i < config_.buffer_count; ++i) {
    Buffer b;
    b.length = config_.frame_size;
    b.fd = memfd_create("plumb-fake-libcamera", MFD_CLOEXEC);
    if (b.fd < 0 || ftruncate(b.fd, static_cast<off_t>(b.length)) != 0) return -errno;
    void* m = mmap(nullptr, b.length, PROT_READ | PROT_WRITE, MAP_SHARED, b.fd, 0);
    if (m == MAP_FAILED) return -errno;
    b.memory = static_cast<uint8_t*>(m);
    buffers_.push_back(b);
  }
  queued_flags_.assign(buffers_.size(), false);
  return static_cast<int>(buffers_.size());
}

std::vector<LcPlane> FakeLcCamera::BufferPlanes(unsigned int index) const {
  std::lock_guard<std::mutex> lock(mutex_);
  if (index >= buffers_.size()) return {};
  return {LcPlane{buffers_[index].fd, 0, static_cast<unsigned int>(buffers_[index].length)}};
}

void FakeLcCamera::FreeBuffers() {
  std::lock_guard<std::mutex> lock(mutex_);
  for (const Buffer& b : buffers_) {
    munmap(b.memory, b.length);  // The client's own mappings keep the pages alive.
    close(b.fd);
  }
  buffers_.clear();
  queued_flags_.clear();
}

int FakeLcCamera::Start(const LcControls& controls) {
  std::unique_lock<std::mutex> lock(mutex_);
  if (disconnected_) return -ENODEV;
  if (!configured_ || buffers_.empty()) return -EINVAL;
  if (running_) return -EBUSY;
  if (controls.frame_duration_us && spec_.has_frame_duration_limits) {
    frame_duration_us_ = std::clamp((*controls.frame_duration_us)[0], spec_.min_frame_duration_us,
                                    spec_.max_frame_duration_us);
  }
  running_ = true;
  next_sequence_ = 0;
  lock.unlock();
  thread_ = std::thread([this] { Run(); });
  return 0;
}

int FakeLcCamera::QueueRequest(unsigned int index, const LcControls& controls) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (disconnected_) return -ENODEV;
  if (!running_) return -EACCES;
  if (index >= buffers_.size()) return -EINVAL;
  if (queued_flags_[index]) return -EBUSY;
  queued_flags_[index] = true;
  queue_.push_back(index);
  last_controls_ = controls;
  if (controls.frame_duration_us && spec_.has_frame_duration_limits) {
    frame_duration_us_ = std::clamp((*controls.frame_duration_us)[0], spec_.min_frame_duration_us,
                                    spec_.max_frame_duration_us);
  }
  cv_.notify_all();
  return 0;
}

int64_t FakeLcCamera::SensorTimestampOf(unsigned int sequence) const {
  std::lock_guard<std::mutex> lock(mutex_);
  const auto it = sensor_timestamps_.find(sequence);
  return it == sensor_timestamps_.end() ? 0 : it->second;
}

void FakeLcCamera::Complete(const LcCompletedRequest& done) {
  std::function<void(const LcCompletedRequest&)> handler;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    handler = on_completed_;
  }
  if (handler) handler(done);
}

void FakeLcCamera::Run() {
  const auto start = std::chrono::steady_clock::now();
  unsigned int frame = 0;
  std::unique_lock<std::mutex> lock(mutex_);
  const int64_t start_ns = MonotonicNowNs();
  int64_t due_ns = start_ns;
  while (running_) {
    if (spec_.paced) {
      due_ns = start_ns + frame_duration_us_.load() * 1000 * static_cast<int64_t>(frame);
      const auto due = start + std::chrono::microseconds(frame_duration_us_.load() * frame);
      if (cv_.wait_until(lock, due, [this] { return !running_; })) break;
      ++frame;
      if (queue_.empty()) {
        ++next_sequence_;  // The sensor's frame found no request: lost.
        continue;
      }
    } else {
      cv_.wait(lock, [this] { return !running_ || !queue_.empty(); });
      if (!running_) break;
    }
    next_sequence_ += static_cast<unsigned int>(drop_next_);
    drop_next_ = 0;
    const unsigned int index = queue_.front();
    queue_.pop_front();
    queued_flags_[index] = false;
    Buffer& b = buffers_[index];
    LcCompletedRequest done;
    done.cookie = index;
    done.sequence = next_sequence_++;
    FakeLcPainter painter = painter_ ? painter_ : FakeLcPainter(&DefaultPattern);
    painter(done.sequence, b.memory, static_cast<int>(config_.size.width),
            static_cast<int>(config_.size.height), static_cast<int>(config_.stride),
            config_.pixel_format);
    // A sensor stamps the start of exposure in hardware: the frame's due time when paced, however
    // late this thread runs; the buffer is stamped when it completes.
    const int64_t now = MonotonicNowNs();
    done.buffer_timestamp_ns = static_cast<uint64_t>(now);
    if (spec_.sensor_timestamp) done.sensor_timestamp_ns = spec_.paced ? due_ns : now - 1'000'000;
    if (spec_.has_exposure) {
      done.exposure_us = last_controls_.exposure_us.value_or(spec_.auto_exposure_us);
    }
    sensor_timestamps_[done.sequence] = done.sensor_timestamp_ns.value_or(0);
    done.bytesused = {static_cast<unsigned int>(b.length)};
    if (short_next_ >= 0) {
      done.bytesused[0] = static_cast<unsigned int>(short_next_);
      short_next_ = -1;
    }
    if (fail_next_) {
      done.frame_status = LcCompletedRequest::FrameStatus::kError;
      fail_next_ = false;
    }
    lock.unlock();
    Complete(done);
    lock.lock();
  }
}

void FakeLcCamera::CancelPendingLocked(std::unique_lock<std::mutex>* lock) {
  std::deque<unsigned int> pending;
  pending.swap(queue_);
  for (unsigned int index : pending) {
    if (index < queued_flags_.size()) queued_flags_[index] = false;
  }
  lock->unlock();
  for (unsigned int index : pending) {
    LcCompletedRequest done;
    done.cookie = index;
    done.cancelled = true;
    done.frame_status = LcCompletedRequest::FrameStatus::kCancelled;
    Complete(done);
  }
  lock->lock();
}

int FakeLcCamera::Stop() {
  std::unique_lock<std::mutex> lock(mutex_);
  const bool was_running = running_;
  running_ = false;
  cv_.notify_all();
  lock.unlock();
  if (thread_.joinable()) thread_.join();
  lock.lock();
  if (was_running) CancelPendingLocked(&lock);
  return disconnected_ ? -ENODEV : 0;
}

void FakeLcCamera::SetRequestCompletedHandler(std::function<void(const LcCompletedRequest&)> h) {
  std::lock_guard<std::mutex> lock(mutex_);
  on_completed_ = std::move(h);
}

void FakeLcCamera::SetDisconnectedHandler(std::function<void()> handler) {
  std::lock_guard<std::mutex> lock(mutex_);
  on_disconnected_ = std::move(handler);
}

void FakeLcCamera::SetPainter(FakeLcPainter painter) {
  std::lock_guard<std::mutex> lock(mutex_);
  painter_ = std::move(painter);
}

void FakeLcCamera::DropFrames(int n) {
  std::lock_guard<std::mutex> lock(mutex_);
  drop_next_ += n;
}

void FakeLcCamera::FailNextFrame() {
  std::lock_guard<std::mutex> lock(mutex_);
  fail_next_ = true;
}

void FakeLcCamera::ShortNextFrame(unsigned int bytes) {
  std::lock_guard<std::mutex> lock(mutex_);
  short_next_ = bytes;
}

void FakeLcCamera::Disconnect() {
  Stop();  // A removed camera's pending requests complete as cancelled.
  std::function<void()> handler;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    disconnected_ = true;
    handler = on_disconnected_;
  }
  if (handler) handler();
}

}  // namespace plumb
