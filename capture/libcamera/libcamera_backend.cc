// SPDX-License-Identifier: Apache-2.0
// The libcamera backend: configuration and validation, controls, buffer mapping, the completed
// request queue, timestamps and drop accounting.
#include "capture/libcamera/libcamera_backend.h"

#include <libcamera/formats.h>
#include <sys/mman.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "capture/device_clock.h"
#include "capture/frame_accounting.h"
#include "solver/io/yaml_options.h"
#include "solver/logging.h"

namespace plumb {
namespace {

namespace lf = libcamera::formats;
using libcamera::CameraConfiguration;

constexpr char kLogCategory[] = "capture.libcamera";

std::string ErrorText(int r) {
  return std::string(std::strerror(-r)) + " (" + std::to_string(r) + ")";
}

enum class Conversion { kNone, kYuyvToGrey, kMjpeg };

struct Choice {
  libcamera::PixelFormat format;
  PixelFormat output = PixelFormat::kMono8;
  Conversion conversion = Conversion::kNone;
};

int BytesPerPixelOf(const libcamera::PixelFormat& f) {
  if (f == lf::YUYV) return 2;
  if (f == lf::RGB888 || f == lf::BGR888) return 3;
  return 1;
}

StatusOr<Choice> ChooseFormat(const std::vector<libcamera::PixelFormat>& offered,
                              const std::string& requested, const std::string& camera) {
  auto has = [&](const libcamera::PixelFormat& f) {
    return std::find(offered.begin(), offered.end(), f) != offered.end();
  };
  std::string names;
  for (const auto& f : offered) names += (names.empty() ? "" : ", ") + f.toString();
  if (names.empty()) names = "none";
  struct Option {
    libcamera::PixelFormat format;
    PixelFormat output;
    Conversion conversion;
  };
  std::vector<Option> options;
  auto add = [&](const libcamera::PixelFormat& f, PixelFormat out, Conversion conv) {
    options.push_back(Option{f, out, conv});
  };
  if (requested.empty()) {
    add(lf::R8, PixelFormat::kMono8, Conversion::kNone);
    add(lf::YUYV, PixelFormat::kYuyv, Conversion::kNone);
    add(lf::BGR888, PixelFormat::kRgb8, Conversion::kNone);
    add(lf::RGB888, PixelFormat::kBgr8, Conversion::kNone);
    add(lf::MJPEG, PixelFormat::kBgr8, Conversion::kMjpeg);
    add(lf::SRGGB8, PixelFormat::kBayerRggb8, Conversion::kNone);
  } else {
    PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(PixelFormat want, ParsePixelFormat(requested), camera);
    switch (want) {
      case PixelFormat::kMono8:
        add(lf::R8, want, Conversion::kNone);
        add(lf::YUYV, want, Conversion::kYuyvToGrey);
        add(lf::MJPEG, want, Conversion::kMjpeg);
        break;
      case PixelFormat::kYuyv:
        add(lf::YUYV, want, Conversion::kNone);
        break;
      case PixelFormat::kRgb8:
        add(lf::BGR888, want, Conversion::kNone);
        add(lf::MJPEG, want, Conversion::kMjpeg);
        break;
      case PixelFormat::kBgr8:
        add(lf::RGB888, want, Conversion::kNone);
        add(lf::MJPEG, want, Conversion::kMjpeg);
        break;
      case PixelFormat::kBayerRggb8:
        add(lf::SRGGB8, want, Conversion::kNone);
        break;
      case PixelFormat::kMono16:
        break;  // libcamera 0.0.3 has no 16-bit grey format.
    }
  }
  for (const Option& o : options) {
    if (has(o.format)) return Choice{o.format, o.output, o.conversion};
  }
  if (requested.empty()) {
    return InvalidArgument(camera + " offers no pixel format plumb can use (offers: " + names +
                           ")");
  }
  return InvalidArgument(camera + " does not offer pixel format " + requested +
                         " (offers: " + names + ")");
}

StatusOr<libcamera::StreamRole> ParseRole(const std::string& s, const std::string& camera) {
  if (s == "video" || s.empty()) return libcamera::StreamRole::VideoRecording;
  if (s == "viewfinder") return libcamera::StreamRole::Viewfinder;
  if (s == "still") return libcamera::StreamRole::StillCapture;
  if (s == "raw") return libcamera::StreamRole::Raw;
  return InvalidArgument(camera + ": libcamera option role=" + s +
                         " must be video, viewfinder, still or raw");
}

// The mapped buffers of one streaming session, shared with the frames that hold them.
class MappedBuffers {
 public:
  struct Map {
    void* base = MAP_FAILED;
    size_t length = 0;
    const uint8_t* data = nullptr;  // Plane 0 inside the mapping.
    size_t size = 0;
  };
  ~MappedBuffers() {
    for (const Map& m : maps) {
      if (m.base != MAP_FAILED) munmap(m.base, m.length);
    }
  }
  void Return(unsigned int index) {
    std::lock_guard<std::mutex> lock(mutex_);
    returned_.push_back(index);
    --held;
  }
  std::vector<unsigned int> TakeReturned() {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<unsigned int> out;
    out.swap(returned_);
    return out;
  }
  std::vector<Map> maps;
  std::atomic<int> held{0};

 private:
  std::mutex mutex_;
  std::vector<unsigned int> returned_;
};

class LibcameraSource final : public FrameSource {
 public:
  LibcameraSource(std::shared_ptr<LcCamera> camera, DeviceInfo info)
      : camera_(std::move(camera)), info_(std::move(info)) {
    camera_->SetRequestCompletedHandler([this](const LcCompletedRequest& done) {
      std::lock_guard<std::mutex> lock(mutex_);
      completed_.push_back(done);
      cv_.notify_all();
    });
    camera_->SetDisconnectedHandler([this] {
      disconnected_ = true;
      std::lock_guard<std::mutex> lock(mutex_);
      cv_.notify_all();
    });
  }
  ~LibcameraSource() override {
    (void)Stop();
    camera_->SetRequestCompletedHandler(nullptr);
    camera_->SetDisconnectedHandler(nullptr);
    camera_->Release();
  }

  const DeviceInfo& info() const override { return info_; }

  Status Configure(const StreamConfig& config) override {
    if (running_) return FailedPrecondition(Name() + ": Configure() while streaming; Stop() first");
    if (disconnected_) return Unavailable(Name() + " was disconnected");
    if (config.buffer_count < 1) {
      return InvalidArgument(Name() + ": buffer_count must be >= 1, got " +
                             std::to_string(config.buffer_count));
    }
    struct Options {
      std::string role;
      bool copy = false;
      bool boottime = false;
      ShutterKind shutter = ShutterKind::kRolling;  // What camera-module sensors nearly all are.
    };
    static const auto* table =
        &(*new io::OptionTable<Options>("libcamera option"))
             .Text("role", &Options::role, "the stream role (default: video)")
             .Enum("copy", &Options::copy, io::ZeroOne<bool>(),
                   "0 | 1: copy frames out of the driver buffers")
             .Enum("sensor_clock", &Options::boottime,
                   std::vector<std::pair<std::string, bool>>{{"monotonic", false},
                                                             {"boottime", true}},
                   "monotonic | boottime: the clock of the sensor timestamps")
             .Enum("shutter", &Options::shutter,
                   std::vector<std::pair<std::string, ShutterKind>>{
                       {"global", ShutterKind::kGlobal}, {"rolling", ShutterKind::kRolling}},
                   "global | rolling: the sensor's shutter (libcamera does not say; default "
                   "rolling)");
    Options options;
    PLUMB_RETURN_IF_ERROR(table->ReadMap(config.options, Name(), &options));
    const std::string& role_name = options.role;
    const bool copy = options.copy;
    const bool boottime = options.boottime;
    const ShutterKind shutter = options.shutter;
    if (config.trigger != TriggerMode::kFreeRun) {
      return Unimplemented(Name() + ": libcamera has no " + TriggerModeName(config.trigger) +
                           " trigger; only free_run");
    }
    PLUMB_ASSIGN_OR_RETURN(libcamera::StreamRole role, ParseRole(role_name, Name()));
    std::optional<LcStreamConfig> generated = camera_->GenerateConfiguration(role);
    if (!generated) {
      return Unimplemented(Name() + " has no stream for the role '" +
                           (role_name.empty() ? "video" : role_name) + "'");
    }
    PLUMB_ASSIGN_OR_RETURN(Choice choice,
                           ChooseFormat(generated->formats, config.pixel_format, Name()));
    LcStreamConfig want = *generated;
    want.pixel_format = choice.format;
    if (config.width > 0) want.size.width = static_cast<unsigned int>(config.width);
    if (config.height > 0) want.size.height = static_cast<unsigned int>(config.height);
    want.buffer_count = static_cast<unsigned int>(config.buffer_count);
    LcStreamConfig got = want;
    const CameraConfiguration::Status status = camera_->Validate(&got);
    if (status == CameraConfiguration::Invalid) {
      return InvalidArgument(Name() + " rejected the configuration " + want.size.toString() + " " +
                             want.pixel_format.toString());
    }
    if (got.pixel_format != want.pixel_format) {
      return InvalidArgument(Name() + " does not offer pixel format " +
                             want.pixel_format.toString() + " (validate() chose " +
                             got.pixel_format.toString() + ")");
    }
    if (got.size != want.size) {
      return InvalidArgument(Name() + " offers no " + want.size.toString() + " " +
                             want.pixel_format.toString() + " (nearest: " + got.size.toString() +
                             ")");
    }
    if (got.buffer_count != want.buffer_count) {
      PLUMB_LOG(kInfo, kLogCategory)
          << Name() << ": " << got.buffer_count << " buffers instead of " << want.buffer_count;
    }
    LcControls controls;
    const LcControlLimits limits = camera_->ControlLimits();
    if (config.frame_rate_hz > 0) {
      if (!limits.frame_duration_us) {
        return Unimplemented(Name() + " cannot set its frame rate (no FrameDurationLimits)");
      }
      const int64_t d = std::llround(1e6 / config.frame_rate_hz);
      if (d < (*limits.frame_duration_us)[0] || d > (*limits.frame_duration_us)[1]) {
        return InvalidArgument(Name() + ": frame rate " + std::to_string(config.frame_rate_hz) +
                               " Hz is outside " +
                               std::to_string(1e6 / (*limits.frame_duration_us)[1]) + ".." +
                               std::to_string(1e6 / (*limits.frame_duration_us)[0]) + " Hz");
      }
      controls.frame_duration_us = std::array<int64_t, 2>{d, d};
    }
    if (config.exposure_us > 0) {
      if (!limits.exposure_us) return Unimplemented(Name() + " has no ExposureTime control");
      const int32_t e = static_cast<int32_t>(std::lround(config.exposure_us));
      if (e < (*limits.exposure_us)[0] || e > (*limits.exposure_us)[1]) {
        return InvalidArgument(Name() + ": exposure " + std::to_string(e) + " us is outside " +
                               std::to_string((*limits.exposure_us)[0]) + ".." +
                               std::to_string((*limits.exposure_us)[1]) + " us");
      }
      controls.exposure_us = e;
    }
    if (config.gain_db >= 0) {
      if (!limits.analogue_gain) return Unimplemented(Name() + " has no AnalogueGain control");
      const float g = static_cast<float>(std::pow(10.0, config.gain_db / 20.0));
      if (g < (*limits.analogue_gain)[0] || g > (*limits.analogue_gain)[1]) {
        return InvalidArgument(Name() + ": gain " + std::to_string(config.gain_db) + " dB (x" +
                               std::to_string(g) + ") is outside x" +
                               std::to_string((*limits.analogue_gain)[0]) + "..x" +
                               std::to_string((*limits.analogue_gain)[1]));
      }
      controls.analogue_gain = g;
    }
    const int r = camera_->Configure();
    if (r < 0) return CameraError("configure()", r);
    stream_ = got;
    choice_ = choice;
    controls_ = controls;
    copy_ = copy;
    boottime_ = boottime;
    info_.shutter = shutter;
    config_ = config;
    configured_ = true;
    return Status::Ok();
  }

  Status Start() override {
    if (running_) return FailedPrecondition(Name() + " is already streaming");
    if (!configured_) PLUMB_RETURN_IF_ERROR(Configure(config_));
    const int n = camera_->AllocateBuffers();
    if (n <= 0) return CameraError("FrameBufferAllocator::allocate()", n == 0 ? -ENOMEM : n);
    auto buffers = std::make_shared<MappedBuffers>();
    const long page = sysconf(_SC_PAGESIZE);
    for (int i = 0; i < n; ++i) {
      const std::vector<LcPlane> planes = camera_->BufferPlanes(static_cast<unsigned int>(i));
      if (planes.empty()) {
        camera_->FreeBuffers();
        return Internal(Name() + ": buffer " + std::to_string(i) + " has no plane");
      }
      MappedBuffers::Map m;
      const size_t aligned = planes[0].offset - planes[0].offset % page;
      m.length = planes[0].length + (planes[0].offset - aligned);
      m.base =
          mmap(nullptr, m.length, PROT_READ, MAP_SHARED, planes[0].fd, static_cast<off_t>(aligned));
      if (m.base == MAP_FAILED) {
        const int e = errno;
        camera_->FreeBuffers();
        return IoError(Name() + ": cannot map buffer " + std::to_string(i) + ": " +
                       std::strerror(e));
      }
      m.data = static_cast<const uint8_t*>(m.base) + (planes[0].offset - aligned);
      m.size = planes[0].length;
      buffers->maps.push_back(m);
    }
    {
      std::lock_guard<std::mutex> lock(mutex_);
      completed_.clear();
    }
    accounting_.Restart(32, false);
    int r = camera_->Start(controls_);
    if (r < 0) {
      camera_->FreeBuffers();
      return CameraError("start()", r);
    }
    for (int i = 0; i < n; ++i) {
      r = camera_->QueueRequest(static_cast<unsigned int>(i), controls_);
      if (r < 0) {
        camera_->Stop();
        camera_->FreeBuffers();
        return CameraError("queueRequest()", r);
      }
    }
    buffers_ = std::move(buffers);
    running_ = true;
    return Status::Ok();
  }

  StatusOr<Frame> NextFrame(std::chrono::milliseconds timeout) override {
    if (!running_) return FailedPrecondition(Name() + ": NextFrame() before Start()");
    const auto deadline = std::chrono::steady_clock::now() + timeout;
    while (true) {
      for (unsigned int index : buffers_->TakeReturned()) {
        const int r = camera_->QueueRequest(index, controls_);
        if (r < 0) return CameraError("queueRequest()", r);
      }
      LcCompletedRequest done;
      {
        std::unique_lock<std::mutex> lock(mutex_);
        auto until = deadline;
        if (buffers_->held > 0) {
          until =
              std::min(deadline, std::chrono::steady_clock::now() + std::chrono::milliseconds(10));
        }
        cv_.wait_until(lock, until, [this] { return !completed_.empty() || disconnected_; });
        if (completed_.empty()) {
          if (disconnected_) return Unavailable(Name() + " was disconnected");
          if (std::chrono::steady_clock::now() < deadline) continue;
          accounting_.CountTimeout();
          return DeadlineExceeded(Name() + ": no frame within " + std::to_string(timeout.count()) +
                                  " ms");
        }
        done = completed_.front();
        completed_.pop_front();
      }
      if (done.cancelled || done.frame_status == LcCompletedRequest::FrameStatus::kCancelled) {
        continue;
      }
      const uint64_t sequence = accounting_.Sequence(done.sequence);
      const auto index = static_cast<unsigned int>(done.cookie);
      if (done.frame_status == LcCompletedRequest::FrameStatus::kError ||
          index >= buffers_->maps.size()) {
        accounting_.CountIncomplete();
        PLUMB_RETURN_IF_ERROR(Requeue(index));
        continue;
      }
      const int w = static_cast<int>(stream_.size.width);
      const int h = static_cast<int>(stream_.size.height);
      const size_t used = done.bytesused.empty() ? 0 : done.bytesused[0];
      const size_t needed = choice_.conversion == Conversion::kMjpeg
                                ? 1
                                : static_cast<size_t>(stream_.stride) * (h - 1) +
                                      static_cast<size_t>(w) * BytesPerPixelOf(choice_.format);
      if (used < needed || used > buffers_->maps[index].size) {
        accounting_.CountIncomplete();
        PLUMB_RETURN_IF_ERROR(Requeue(index));
        return InvalidArgument(Name() + ": frame " + std::to_string(sequence) + " holds " +
                               std::to_string(used) + " bytes, but a " + stream_.size.toString() +
                               " " + choice_.format.toString() + " image needs " +
                               std::to_string(needed));
      }
      StatusOr<Frame> frame = MakeFrame(index, used, sequence, done);
      if (!frame.ok()) {
        accounting_.CountIncomplete();
        return frame.status();
      }
      accounting_.CountDelivered(*frame);
      return frame;
    }
  }

  Status Stop() override {
    if (!running_) return Status::Ok();
    running_ = false;
    const int r = camera_->Stop();  // Pending requests complete as cancelled.
    {
      std::lock_guard<std::mutex> lock(mutex_);
      completed_.clear();
    }
    buffers_.reset();  // Unmapped now, or when the last frame holding one is released.
    camera_->FreeBuffers();
    if (r < 0 && r != -ENODEV) return CameraError("stop()", r);
    return Status::Ok();
  }

  CaptureStats stats() const override { return accounting_.stats(); }

 private:
  std::string Name() const { return "camera '" + info_.id + "'"; }

  Status CameraError(const std::string& call, int r) const {
    if (r == -ENODEV) return Unavailable(Name() + " was disconnected (" + call + ")");
    if (r == -EACCES || r == -EBUSY) {
      return FailedPrecondition(Name() + ": " + call + " refused: " + ErrorText(r));
    }
    return IoError(Name() + ": " + call + " failed: " + ErrorText(r));
  }

  Status Requeue(unsigned int index) {
    const int r = camera_->QueueRequest(index, controls_);
    return r < 0 ? CameraError("queueRequest()", r) : Status::Ok();
  }

  StatusOr<Frame> MakeFrame(unsigned int index, size_t used, uint64_t sequence,
                            const LcCompletedRequest& done) {
    const MappedBuffers::Map& m = buffers_->maps[index];
    const int w = static_cast<int>(stream_.size.width);
    const int h = static_cast<int>(stream_.size.height);
    const int stride = static_cast<int>(stream_.stride);
    Frame frame;
    if (choice_.conversion == Conversion::kNone && !copy_) {
      frame.image = ImageView{m.data, w, h, stride, choice_.output};
      std::shared_ptr<MappedBuffers> buffers = buffers_;
      ++buffers->held;
      frame.storage = std::shared_ptr<const void>(
          m.data, [buffers, index](const void*) { buffers->Return(index); });
    } else {
      std::vector<uint8_t> pixels;
      int out_stride = 0;
      if (choice_.conversion == Conversion::kNone) {
        pixels.assign(m.data, m.data + static_cast<size_t>(stride) * h);
        out_stride = stride;
      } else if (choice_.conversion == Conversion::kYuyvToGrey) {
        pixels.resize(static_cast<size_t>(w) * h);
        for (int y = 0; y < h; ++y) {
          const uint8_t* row = m.data + static_cast<size_t>(y) * stride;
          uint8_t* out = pixels.data() + static_cast<size_t>(y) * w;
          for (size_t x = 0; x < static_cast<size_t>(w); ++x) out[x] = row[2 * x];
        }
      } else {
        const cv::Mat encoded(1, static_cast<int>(used), CV_8UC1, const_cast<uint8_t*>(m.data));
        cv::Mat image =
            cv::imdecode(encoded, choice_.output == PixelFormat::kMono8 ? cv::IMREAD_GRAYSCALE
                                                                        : cv::IMREAD_COLOR);
        if (image.empty() || image.cols != w || image.rows != h) {
          PLUMB_RETURN_IF_ERROR(Requeue(index));
          return InvalidArgument(Name() + ": frame " + std::to_string(sequence) +
                                 " is not a decodable " + stream_.size.toString() + " MJPEG image");
        }
        if (choice_.output == PixelFormat::kRgb8) cv::cvtColor(image, image, cv::COLOR_BGR2RGB);
        pixels.assign(image.data, image.data + image.total() * image.elemSize());
      }
      PLUMB_RETURN_IF_ERROR(Requeue(index));
      frame = Frame::FromPixels(std::move(pixels), w, h, choice_.output, out_stride);
    }
    frame.camera_id = info_.id;
    frame.sequence = sequence;
    // SensorTimestamp is the start of the exposure of the first row: the frame's time is its
    // mid-exposure, half the metadata's ExposureTime later. Without it, the buffer's completion
    // stamp is kept as it is.
    const int64_t device_ns =
        done.sensor_timestamp_ns
            ? MidExposureNs(*done.sensor_timestamp_ns, /*stamp_at_start=*/true,
                            done.exposure_us ? int64_t{*done.exposure_us} * 1000 : 0)
            : static_cast<int64_t>(done.buffer_timestamp_ns);
    if (device_ns > 0) {
      frame.device_timestamp_ns = device_ns;
      frame.timestamp_ns =
          device_ns + (boottime_ ? RealtimeMinusBoottimeNs() : RealtimeMinusMonotonicNs());
    } else {
      frame.timestamp_ns = RealtimeNowNs();
    }
    return frame;
  }

  std::shared_ptr<LcCamera> camera_;
  DeviceInfo info_;
  StreamConfig config_;
  bool configured_ = false;
  bool copy_ = false;
  bool boottime_ = false;
  LcStreamConfig stream_;
  Choice choice_;
  LcControls controls_;
  std::atomic<bool> running_{false};
  std::atomic<bool> disconnected_{false};
  std::shared_ptr<MappedBuffers> buffers_;
  FrameAccounting accounting_;
  mutable std::mutex mutex_;  // completed_.
  std::condition_variable cv_;
  std::deque<LcCompletedRequest> completed_;
};

}  // namespace

LibcameraBackend::LibcameraBackend() : manager_(SystemLibcameraManager()) {}
LibcameraBackend::LibcameraBackend(std::shared_ptr<LcManager> manager)
    : manager_(std::move(manager)) {}

Status LibcameraBackend::StartManager() {
  const int r = manager_->Start();
  if (r < 0) return Unavailable("libcamera: CameraManager failed to start: " + ErrorText(r));
  return Status::Ok();
}

StatusOr<std::vector<DeviceInfo>> LibcameraBackend::Enumerate() {
  PLUMB_RETURN_IF_ERROR(StartManager());
  std::vector<DeviceInfo> devices;
  for (const std::shared_ptr<LcCamera>& c : manager_->Cameras()) {
    DeviceInfo d;
    d.backend = "libcamera";
    d.id = c->Id();
    d.model = c->Model();
    devices.push_back(std::move(d));
  }
  return devices;
}

StatusOr<std::unique_ptr<FrameSource>> LibcameraBackend::Open(const std::string& device_id) {
  if (device_id.empty()) return InvalidArgument("libcamera: empty camera id");
  PLUMB_RETURN_IF_ERROR(StartManager());
  const std::vector<std::shared_ptr<LcCamera>> cameras = manager_->Cameras();
  std::shared_ptr<LcCamera> camera;
  std::string known;
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i]->Id() == device_id || cameras[i]->Model() == device_id ||
        std::to_string(i) == device_id) {
      camera = cameras[i];
    }
    known += (known.empty() ? "" : ", ") + cameras[i]->Id();
  }
  if (camera == nullptr) {
    return NotFound("no libcamera camera '" + device_id +
                    "' (found: " + (known.empty() ? "none" : known) + ")");
  }
  const int r = camera->Acquire();
  if (r == -EBUSY) {
    return FailedPrecondition("camera '" + device_id + "' is in use (acquire(): " + ErrorText(r) +
                              ")");
  }
  if (r < 0) {
    return Unavailable("camera '" + device_id + "': acquire() failed: " + ErrorText(r));
  }
  DeviceInfo info;
  info.backend = "libcamera";
  info.id = device_id;
  info.model = camera->Model();
  info.address = camera->Id();
  return std::unique_ptr<FrameSource>(new LibcameraSource(std::move(camera), std::move(info)));
}

}  // namespace plumb

PLUMB_REGISTER_BACKEND(libcamera, LibcameraBackend)
