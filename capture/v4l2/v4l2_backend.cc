// SPDX-License-Identifier: Apache-2.0
// The V4L2 backend: capability and format negotiation, the mmap buffer pool, dequeueing with
// poll, timestamp mapping, drop accounting and format conversion.
#include "capture/v4l2/v4l2_backend.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/mman.h>

#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <map>
#include <mutex>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <optional>

#include "capture/device_clock.h"
#include "capture/frame_accounting.h"
#include "solver/io/yaml_options.h"
#include "solver/logging.h"

namespace plumb {
namespace {

constexpr char kLogCategory[] = "capture.v4l2";

std::string ErrnoText(int e) {
  static const std::map<int, const char*> kNames = {
      {ENODEV, "ENODEV"}, {ENOENT, "ENOENT"}, {EINVAL, "EINVAL"}, {EBUSY, "EBUSY"},
      {EAGAIN, "EAGAIN"}, {EIO, "EIO"},       {ENOTTY, "ENOTTY"}, {EACCES, "EACCES"},
      {ENXIO, "ENXIO"},   {ERANGE, "ERANGE"}, {ENOMEM, "ENOMEM"}, {EPERM, "EPERM"}};
  auto it = kNames.find(e);
  const std::string name = it != kNames.end() ? it->second : "errno " + std::to_string(e);
  return name + ": " + std::strerror(e);
}

enum class Conversion { kNone, kYuyvToGrey, kMjpeg, kSwapRedBlue };

struct FormatChoice {
  uint32_t fourcc = 0;
  PixelFormat output = PixelFormat::kMono8;
  Conversion conversion = Conversion::kNone;
};

bool NativeFormat(uint32_t fourcc, PixelFormat* out) {
  switch (fourcc) {
    case V4L2_PIX_FMT_GREY:
      *out = PixelFormat::kMono8;
      return true;
    case V4L2_PIX_FMT_Y16:
      *out = PixelFormat::kMono16;
      return true;
    case V4L2_PIX_FMT_YUYV:
      *out = PixelFormat::kYuyv;
      return true;
    case V4L2_PIX_FMT_RGB24:
      *out = PixelFormat::kRgb8;
      return true;
    case V4L2_PIX_FMT_BGR24:
      *out = PixelFormat::kBgr8;
      return true;
    case V4L2_PIX_FMT_SRGGB8:
      *out = PixelFormat::kBayerRggb8;
      return true;
    default:
      return false;
  }
}

uint32_t NativeFourcc(PixelFormat f) {
  switch (f) {
    case PixelFormat::kMono8:
      return V4L2_PIX_FMT_GREY;
    case PixelFormat::kMono16:
      return V4L2_PIX_FMT_Y16;
    case PixelFormat::kYuyv:
      return V4L2_PIX_FMT_YUYV;
    case PixelFormat::kRgb8:
      return V4L2_PIX_FMT_RGB24;
    case PixelFormat::kBgr8:
      return V4L2_PIX_FMT_BGR24;
    case PixelFormat::kBayerRggb8:
      return V4L2_PIX_FMT_SRGGB8;
  }
  return 0;
}

StatusOr<FormatChoice> ChooseFormat(const std::vector<uint32_t>& offered,
                                    const std::string& requested, const std::string& camera) {
  auto has = [&](uint32_t f) {
    return std::find(offered.begin(), offered.end(), f) != offered.end();
  };
  std::string names;
  for (uint32_t f : offered) names += (names.empty() ? "" : ", ") + FourccName(f);
  if (names.empty()) names = "none";
  FormatChoice c;
  if (requested.empty()) {
    for (uint32_t f : {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV, V4L2_PIX_FMT_MJPEG, V4L2_PIX_FMT_RGB24,
                       V4L2_PIX_FMT_BGR24, V4L2_PIX_FMT_Y16, V4L2_PIX_FMT_SRGGB8}) {
      if (!has(f)) continue;
      c.fourcc = f;
      if (f == V4L2_PIX_FMT_MJPEG) {
        c.output = PixelFormat::kBgr8;
        c.conversion = Conversion::kMjpeg;
      } else {
        NativeFormat(f, &c.output);
      }
      return c;
    }
    return InvalidArgument(camera + " offers no pixel format plumb can use (offers: " + names +
                           ")");
  }
  PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(PixelFormat want, ParsePixelFormat(requested), camera);
  c.output = want;
  if (has(NativeFourcc(want))) {
    c.fourcc = NativeFourcc(want);
    return c;
  }
  if (want == PixelFormat::kMono8 && has(V4L2_PIX_FMT_YUYV)) {
    c.fourcc = V4L2_PIX_FMT_YUYV;
    c.conversion = Conversion::kYuyvToGrey;
    return c;
  }
  if ((want == PixelFormat::kMono8 || want == PixelFormat::kBgr8 || want == PixelFormat::kRgb8) &&
      has(V4L2_PIX_FMT_MJPEG)) {
    c.fourcc = V4L2_PIX_FMT_MJPEG;
    c.conversion = Conversion::kMjpeg;
    return c;
  }
  if (want == PixelFormat::kRgb8 && has(V4L2_PIX_FMT_BGR24)) {
    c.fourcc = V4L2_PIX_FMT_BGR24;
    c.conversion = Conversion::kSwapRedBlue;
    return c;
  }
  if (want == PixelFormat::kBgr8 && has(V4L2_PIX_FMT_RGB24)) {
    c.fourcc = V4L2_PIX_FMT_RGB24;
    c.conversion = Conversion::kSwapRedBlue;
    return c;
  }
  return InvalidArgument(camera + " does not offer pixel format " + requested +
                         " (offers: " + names + ")");
}

// The mmap'd driver buffers of one streaming session. Frames that hold a buffer share the pool;
// when one is released its index waits here until the grab thread queues it again.
class BufferPool {
 public:
  struct Mapping {
    void* address = nullptr;
    size_t length = 0;
  };
  explicit BufferPool(std::shared_ptr<V4l2Io> io) : io_(std::move(io)) {}
  ~BufferPool() {
    for (const Mapping& m : mappings) {
      if (m.address != nullptr) io_->Munmap(m.address, m.length);
    }
  }
  void Return(int index) {
    std::lock_guard<std::mutex> lock(mutex_);
    returned_.push_back(index);
    --held;
  }
  std::vector<int> TakeReturned() {
    std::lock_guard<std::mutex> lock(mutex_);
    std::vector<int> out;
    out.swap(returned_);
    return out;
  }

  std::vector<Mapping> mappings;
  std::atomic<int> held{0};  // Buffers inside frames.

 private:
  std::shared_ptr<V4l2Io> io_;
  std::mutex mutex_;
  std::vector<int> returned_;
};

// The StreamConfig::options of a V4L2 camera.
struct V4l2StreamOptions {
  bool copy = false;
  ShutterKind shutter = ShutterKind::kRolling;  // What webcam sensors nearly all are.
};

Status ReadStreamOptions(const StreamConfig& config, const std::string& name,
                         V4l2StreamOptions* out) {
  using O = V4l2StreamOptions;
  static const auto* table =
      &(*new io::OptionTable<O>("v4l2 option"))
           .Enum("copy", &O::copy, io::ZeroOne<bool>(),
                 "0 | 1: copy frames out of the driver buffers")
           .Enum("shutter", &O::shutter,
                 std::vector<std::pair<std::string, ShutterKind>>{
                     {"global", ShutterKind::kGlobal}, {"rolling", ShutterKind::kRolling}},
                 "global | rolling: the sensor's shutter (V4L2 does not say; default rolling)");
  return table->ReadMap(config.options, name, out);
}

class V4l2Source final : public FrameSource {
 public:
  V4l2Source(std::shared_ptr<V4l2Io> io, std::string path, int fd, DeviceInfo info)
      : io_(std::move(io)), path_(std::move(path)), fd_(fd), info_(std::move(info)) {}

  ~V4l2Source() override {
    (void)Stop();
    pool_.reset();
    io_->Close(fd_);
  }

  const DeviceInfo& info() const override { return info_; }

  Status Configure(const StreamConfig& config) override {
    if (streaming_) {
      return FailedPrecondition(Name() + ": Configure() while streaming; Stop() first");
    }
    if (config.buffer_count < 1) {
      return InvalidArgument(Name() + ": buffer_count must be >= 1, got " +
                             std::to_string(config.buffer_count));
    }
    V4l2StreamOptions stream;
    PLUMB_RETURN_IF_ERROR(ReadStreamOptions(config, Name(), &stream));
    const bool copy = stream.copy;
    if (config.trigger != TriggerMode::kFreeRun) {
      return Unimplemented(Name() + ": V4L2 has no " + TriggerModeName(config.trigger) +
                           " trigger; only free_run");
    }
    // Formats the device offers: ENUM_FMT until EINVAL.
    std::vector<uint32_t> offered;
    for (uint32_t i = 0; i < 256; ++i) {
      v4l2_fmtdesc d{};
      d.index = i;
      d.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      if (io_->Ioctl(fd_, VIDIOC_ENUM_FMT, &d) != 0) {
        if (errno == EINVAL) break;
        return DeviceError("VIDIOC_ENUM_FMT", errno);
      }
      offered.push_back(d.pixelformat);
    }
    PLUMB_ASSIGN_OR_RETURN(FormatChoice choice, ChooseFormat(offered, config.pixel_format, Name()));

    v4l2_format current{};
    current.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (io_->Ioctl(fd_, VIDIOC_G_FMT, &current) != 0) return DeviceError("VIDIOC_G_FMT", errno);
    v4l2_format f{};
    f.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    f.fmt.pix.pixelformat = choice.fourcc;
    f.fmt.pix.width = config.width > 0 ? config.width : current.fmt.pix.width;
    f.fmt.pix.height = config.height > 0 ? config.height : current.fmt.pix.height;
    f.fmt.pix.field = V4L2_FIELD_NONE;
    const uint32_t want_w = f.fmt.pix.width;
    const uint32_t want_h = f.fmt.pix.height;
    if (io_->Ioctl(fd_, VIDIOC_S_FMT, &f) != 0) return DeviceError("VIDIOC_S_FMT", errno);
    if (f.fmt.pix.pixelformat != choice.fourcc) {
      return InvalidArgument(Name() + " refused pixel format " + FourccName(choice.fourcc) +
                             " (the driver chose " + FourccName(f.fmt.pix.pixelformat) + ")");
    }
    if (f.fmt.pix.width != want_w || f.fmt.pix.height != want_h) {
      return InvalidArgument(Name() + " offers no " + std::to_string(want_w) + "x" +
                             std::to_string(want_h) + " " + FourccName(choice.fourcc) +
                             " (nearest: " + std::to_string(f.fmt.pix.width) + "x" +
                             std::to_string(f.fmt.pix.height) + ")");
    }
    if (config.offset_x > 0 || config.offset_y > 0) {
      v4l2_selection sel{};
      sel.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      sel.target = V4L2_SEL_TGT_CROP;
      sel.r.left = config.offset_x;
      sel.r.top = config.offset_y;
      sel.r.width = f.fmt.pix.width;
      sel.r.height = f.fmt.pix.height;
      if (io_->Ioctl(fd_, VIDIOC_S_SELECTION, &sel) != 0) {
        if (errno == ENOTTY || errno == EINVAL) {
          return Unimplemented(Name() + " cannot crop (VIDIOC_S_SELECTION: " + ErrnoText(errno) +
                               "): ROI offsets are not available");
        }
        return DeviceError("VIDIOC_S_SELECTION", errno);
      }
      if (sel.r.left != config.offset_x || sel.r.top != config.offset_y) {
        return InvalidArgument(Name() + " moved the crop offset to " + std::to_string(sel.r.left) +
                               "," + std::to_string(sel.r.top));
      }
    }
    if (config.frame_rate_hz > 0) {
      v4l2_streamparm p{};
      p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      if (io_->Ioctl(fd_, VIDIOC_G_PARM, &p) != 0 ||
          (p.parm.capture.capability & V4L2_CAP_TIMEPERFRAME) == 0) {
        return Unimplemented(Name() + " cannot set its frame rate (no V4L2_CAP_TIMEPERFRAME)");
      }
      p = v4l2_streamparm{};
      p.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      p.parm.capture.timeperframe.numerator = 1000;
      p.parm.capture.timeperframe.denominator =
          static_cast<uint32_t>(std::lround(config.frame_rate_hz * 1000));
      if (io_->Ioctl(fd_, VIDIOC_S_PARM, &p) != 0) return DeviceError("VIDIOC_S_PARM", errno);
      const v4l2_fract t = p.parm.capture.timeperframe;
      const double actual = t.numerator > 0 ? static_cast<double>(t.denominator) / t.numerator : 0;
      if (std::abs(actual - config.frame_rate_hz) > 0.01 * config.frame_rate_hz) {
        return InvalidArgument(Name() + " cannot run at " + std::to_string(config.frame_rate_hz) +
                               " Hz (the driver chose " + std::to_string(actual) + " Hz)");
      }
    }
    if (config.exposure_us > 0) {
      v4l2_control manual{V4L2_CID_EXPOSURE_AUTO, V4L2_EXPOSURE_MANUAL};
      PLUMB_RETURN_IF_ERROR(SetControl(&manual, "auto exposure off"));
      v4l2_control exposure{V4L2_CID_EXPOSURE_ABSOLUTE,
                            static_cast<int32_t>(std::lround(config.exposure_us / 100.0))};
      PLUMB_RETURN_IF_ERROR(
          SetControl(&exposure, "exposure " + std::to_string(config.exposure_us) + " us"));
    }
    if (config.gain_db >= 0) {
      v4l2_control gain{V4L2_CID_GAIN, static_cast<int32_t>(std::lround(config.gain_db))};
      PLUMB_RETURN_IF_ERROR(SetControl(&gain, "gain " + std::to_string(config.gain_db)));
    }
    format_ = f.fmt.pix;
    choice_ = choice;
    copy_ = copy;
    info_.shutter = stream.shutter;
    config_ = config;
    configured_ = true;
    return Status::Ok();
  }

  Status Start() override {
    if (streaming_) return FailedPrecondition(Name() + " is already streaming");
    if (!configured_) PLUMB_RETURN_IF_ERROR(Configure(config_));
    v4l2_requestbuffers req{};
    req.count = static_cast<uint32_t>(config_.buffer_count);
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    if (io_->Ioctl(fd_, VIDIOC_REQBUFS, &req) != 0) {
      std::shared_ptr<BufferPool> previous = previous_pool_.lock();
      if (errno == EBUSY && previous != nullptr) {
        return FailedPrecondition(Name() + ": " + std::to_string(previous->held.load()) +
                                  " frames of the previous stream still hold driver buffers");
      }
      return DeviceError("VIDIOC_REQBUFS", errno);
    }
    if (req.count < 1) return Unavailable(Name() + " granted no buffers");
    auto pool = std::make_shared<BufferPool>(io_);
    for (uint32_t i = 0; i < req.count; ++i) {
      v4l2_buffer b{};
      b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b.memory = V4L2_MEMORY_MMAP;
      b.index = i;
      if (io_->Ioctl(fd_, VIDIOC_QUERYBUF, &b) != 0) {
        return ReleaseAfter(DeviceError("VIDIOC_QUERYBUF", errno), &pool);
      }
      void* address = io_->Mmap(b.length, PROT_READ | PROT_WRITE, MAP_SHARED, fd_, b.m.offset);
      if (address == MAP_FAILED) return ReleaseAfter(DeviceError("mmap", errno), &pool);
      pool->mappings.push_back({address, b.length});
    }
    for (uint32_t i = 0; i < req.count; ++i) {
      Status s = Queue(static_cast<int>(i));
      if (!s.ok()) return ReleaseAfter(s, &pool);
    }
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    if (io_->Ioctl(fd_, VIDIOC_STREAMON, &type) != 0) {
      return ReleaseAfter(DeviceError("VIDIOC_STREAMON", errno), &pool);
    }
    pool_ = std::move(pool);
    accounting_.Restart(32, false);
    // The exposure time (100 us units), for mid-exposure timestamps; unknown without the control.
    v4l2_control exposure{V4L2_CID_EXPOSURE_ABSOLUTE, 0};
    exposure_ns_ = io_->Ioctl(fd_, VIDIOC_G_CTRL, &exposure) == 0 && exposure.value > 0
                       ? static_cast<int64_t>(exposure.value) * 100'000
                       : 0;
    streaming_ = true;
    return Status::Ok();
  }

  StatusOr<Frame> NextFrame(std::chrono::milliseconds timeout) override {
    if (!streaming_) return FailedPrecondition(Name() + ": NextFrame() before Start()");
    const int64_t deadline = MonotonicNowNs() + static_cast<int64_t>(timeout.count()) * 1'000'000;
    while (true) {
      for (int index : pool_->TakeReturned()) PLUMB_RETURN_IF_ERROR(Queue(index));
      int remaining_ms =
          static_cast<int>(std::max<int64_t>(0, (deadline - MonotonicNowNs()) / 1'000'000));
      // While frames hold driver buffers, wake up often to queue the ones they release.
      if (pool_->held > 0) remaining_ms = std::min(remaining_ms, 10);
      pollfd p{fd_, POLLIN, 0};
      const int r = io_->Poll(&p, 1, remaining_ms);
      if (r < 0) {
        if (errno == EINTR) continue;
        return DeviceError("poll", errno);
      }
      if (r == 0) {
        if (MonotonicNowNs() < deadline) continue;
        accounting_.CountTimeout();
        const int held = pool_->held.load();
        return DeadlineExceeded(Name() + ": no frame within " + std::to_string(timeout.count()) +
                                " ms" +
                                (held == static_cast<int>(pool_->mappings.size())
                                     ? " (every driver buffer is held by an unreleased frame)"
                                     : ""));
      }
      v4l2_buffer b{};
      b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      b.memory = V4L2_MEMORY_MMAP;
      if (io_->Ioctl(fd_, VIDIOC_DQBUF, &b) != 0) {
        const int e = errno;
        if (e == EAGAIN) {
          if ((p.revents & (POLLERR | POLLHUP)) != 0 && (p.revents & POLLIN) == 0) {
            return IoError(Name() + ": poll reported an error and no buffer is ready");
          }
          continue;
        }
        return DeviceError("VIDIOC_DQBUF", e);
      }
      const uint64_t sequence = accounting_.Sequence(b.sequence);
      if ((b.flags & V4L2_BUF_FLAG_ERROR) != 0 ||
          (choice_.fourcc == V4L2_PIX_FMT_MJPEG && b.bytesused == 0)) {
        accounting_.CountIncomplete();
        PLUMB_RETURN_IF_ERROR(Queue(static_cast<int>(b.index)));
        continue;
      }
      const uint32_t needed = choice_.fourcc == V4L2_PIX_FMT_MJPEG
                                  ? 1
                                  : format_.bytesperline * (format_.height - 1) +
                                        format_.width * BytesPerFourcc(choice_.fourcc);
      if (b.bytesused < needed || b.index >= pool_->mappings.size() ||
          b.bytesused > pool_->mappings[b.index].length) {
        accounting_.CountIncomplete();
        PLUMB_RETURN_IF_ERROR(Queue(static_cast<int>(b.index)));
        return InvalidArgument(Name() + ": frame " + std::to_string(sequence) + " holds " +
                               std::to_string(b.bytesused) + " bytes, but a " +
                               std::to_string(format_.width) + "x" +
                               std::to_string(format_.height) + " " + FourccName(choice_.fourcc) +
                               " image needs " + std::to_string(needed));
      }
      StatusOr<Frame> frame = MakeFrame(b, sequence);
      if (!frame.ok()) {
        accounting_.CountIncomplete();
        PLUMB_RETURN_IF_ERROR(Queue(static_cast<int>(b.index)));
        return frame.status();
      }
      accounting_.CountDelivered(*frame);
      return frame;
    }
  }

  Status Stop() override {
    if (!streaming_) return Status::Ok();
    streaming_ = false;
    int type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    Status status = Status::Ok();
    if (io_->Ioctl(fd_, VIDIOC_STREAMOFF, &type) != 0 && errno != ENODEV) {
      status = DeviceError("VIDIOC_STREAMOFF", errno);
    }
    const bool held = pool_ != nullptr && pool_->held > 0;
    previous_pool_ = pool_;
    pool_.reset();  // Unmaps every buffer now, or when the last frame holding one is gone.
    if (!held) {
      v4l2_requestbuffers req{};
      req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
      req.memory = V4L2_MEMORY_MMAP;
      io_->Ioctl(fd_, VIDIOC_REQBUFS, &req);  // The driver frees them.
    }
    return status;
  }

  CaptureStats stats() const override { return accounting_.stats(); }

 private:
  std::string Name() const { return "camera '" + info_.id + "' (" + path_ + ")"; }

  static int BytesPerFourcc(uint32_t fourcc) {
    PixelFormat f;
    return NativeFormat(fourcc, &f) ? BytesPerPixel(f) : 1;
  }

  Status DeviceError(const char* call, int e) const {
    if (e == ENODEV || e == ENXIO) {
      return Unavailable(Name() + " disappeared (" + call + ": " + ErrnoText(e) + ")");
    }
    return IoError(Name() + ": " + call + " failed: " + ErrnoText(e));
  }

  Status ReleaseAfter(Status s, std::shared_ptr<BufferPool>* pool) {
    pool->reset();
    v4l2_requestbuffers req{};
    req.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    req.memory = V4L2_MEMORY_MMAP;
    io_->Ioctl(fd_, VIDIOC_REQBUFS, &req);
    return s;
  }

  Status Queue(int index) {
    v4l2_buffer b{};
    b.type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
    b.memory = V4L2_MEMORY_MMAP;
    b.index = static_cast<uint32_t>(index);
    if (io_->Ioctl(fd_, VIDIOC_QBUF, &b) != 0) return DeviceError("VIDIOC_QBUF", errno);
    return Status::Ok();
  }

  StatusOr<Frame> MakeFrame(const v4l2_buffer& b, uint64_t sequence) {
    const auto* data = static_cast<const uint8_t*>(pool_->mappings[b.index].address);
    const int w = static_cast<int>(format_.width);
    const int h = static_cast<int>(format_.height);
    const int stride = static_cast<int>(format_.bytesperline);
    Frame frame;
    if (choice_.conversion == Conversion::kNone && !copy_) {
      frame.image.data = data;
      frame.image.width = w;
      frame.image.height = h;
      frame.image.stride_bytes = stride;
      frame.image.format = choice_.output;
      std::shared_ptr<BufferPool> pool = pool_;
      const int index = static_cast<int>(b.index);
      ++pool->held;
      frame.storage = std::shared_ptr<const void>(data, [pool, index](const void*) {
        pool->Return(index);  // Queued again by the grab thread.
      });
    } else {
      StatusOr<Frame> converted = Convert(data, b.bytesused, w, h, stride);
      PLUMB_RETURN_IF_ERROR(Queue(static_cast<int>(b.index)));  // Requeue the buffer either way.
      if (!converted.ok()) return converted.status();
      frame = std::move(*converted);
    }
    frame.camera_id = info_.id;
    frame.sequence = sequence;
    const int64_t device_ns =
        static_cast<int64_t>(b.timestamp.tv_sec) * 1'000'000'000 + b.timestamp.tv_usec * 1000;
    if ((b.flags & V4L2_BUF_FLAG_TIMESTAMP_MASK) == V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC &&
        device_ns > 0) {
      // The driver stamps the start of the exposure (SOE) or the end of the frame (EOF, also
      // what older drivers without the flag mean): the frame's time is its mid-exposure.
      const bool at_start =
          (b.flags & V4L2_BUF_FLAG_TSTAMP_SRC_MASK) == V4L2_BUF_FLAG_TSTAMP_SRC_SOE;
      const int64_t mid_ns = MidExposureNs(device_ns, at_start, exposure_ns_);
      frame.device_timestamp_ns = mid_ns;
      frame.timestamp_ns = mid_ns + RealtimeMinusMonotonicNs();
    } else {
      frame.timestamp_ns = RealtimeNowNs();
    }
    return frame;
  }

  StatusOr<Frame> Convert(const uint8_t* data, uint32_t bytes, int w, int h, int stride) {
    switch (choice_.conversion) {
      case Conversion::kNone: {
        std::vector<uint8_t> copy(data, data + static_cast<size_t>(stride) * h);
        return Frame::FromPixels(std::move(copy), w, h, choice_.output, stride);
      }
      case Conversion::kYuyvToGrey: {
        std::vector<uint8_t> grey(static_cast<size_t>(w) * h);
        for (int y = 0; y < h; ++y) {
          const uint8_t* row = data + static_cast<size_t>(y) * stride;
          uint8_t* out = grey.data() + static_cast<size_t>(y) * w;
          for (size_t x = 0; x < static_cast<size_t>(w); ++x) out[x] = row[2 * x];
        }
        return Frame::FromPixels(std::move(grey), w, h, PixelFormat::kMono8);
      }
      case Conversion::kSwapRedBlue: {
        std::vector<uint8_t> out(static_cast<size_t>(w) * h * 3);
        for (int y = 0; y < h; ++y) {
          const uint8_t* row = data + static_cast<size_t>(y) * stride;
          uint8_t* o = out.data() + static_cast<size_t>(y) * w * 3;
          for (size_t x = 0; x < static_cast<size_t>(w); ++x) {
            o[3 * x] = row[3 * x + 2];
            o[3 * x + 1] = row[3 * x + 1];
            o[3 * x + 2] = row[3 * x];
          }
        }
        return Frame::FromPixels(std::move(out), w, h, choice_.output);
      }
      case Conversion::kMjpeg: {
        const cv::Mat encoded(1, static_cast<int>(bytes), CV_8UC1, const_cast<uint8_t*>(data));
        const bool grey = choice_.output == PixelFormat::kMono8;
        cv::Mat image = cv::imdecode(encoded, grey ? cv::IMREAD_GRAYSCALE : cv::IMREAD_COLOR);
        if (image.empty()) {
          return InvalidArgument(Name() + ": a " + std::to_string(bytes) +
                                 "-byte MJPEG frame could not be decoded");
        }
        if (image.cols != w || image.rows != h) {
          return InvalidArgument(Name() + ": MJPEG frame decodes to " + std::to_string(image.cols) +
                                 "x" + std::to_string(image.rows) + ", the format says " +
                                 std::to_string(w) + "x" + std::to_string(h));
        }
        if (choice_.output == PixelFormat::kRgb8) cv::cvtColor(image, image, cv::COLOR_BGR2RGB);
        const int channels = image.channels();
        std::vector<uint8_t> pixels(image.data, image.data + static_cast<size_t>(w) * h * channels);
        return Frame::FromPixels(std::move(pixels), w, h, choice_.output);
      }
    }
    return Internal("unknown conversion");
  }

  Status SetControl(v4l2_control* control, const std::string& what) {
    v4l2_queryctrl q{};
    q.id = control->id;
    if (io_->Ioctl(fd_, VIDIOC_QUERYCTRL, &q) != 0 || (q.flags & V4L2_CTRL_FLAG_DISABLED) != 0) {
      return Unimplemented(Name() + " has no control for " + what);
    }
    if (control->value < q.minimum || control->value > q.maximum) {
      return InvalidArgument(Name() + ": " + what + " is outside the device's range " +
                             std::to_string(q.minimum) + ".." + std::to_string(q.maximum));
    }
    if (io_->Ioctl(fd_, VIDIOC_S_CTRL, control) != 0) {
      if (errno == ERANGE || errno == EINVAL) {
        return InvalidArgument(Name() + " refused " + what + " (" + ErrnoText(errno) + ")");
      }
      return DeviceError("VIDIOC_S_CTRL", errno);
    }
    return Status::Ok();
  }

  std::shared_ptr<V4l2Io> io_;
  std::string path_;
  int fd_;
  DeviceInfo info_;
  StreamConfig config_;
  bool configured_ = false;
  bool copy_ = false;
  int64_t exposure_ns_ = 0;  // At Start(); 0 = unknown (stamps as the driver gives them).
  v4l2_pix_format format_{};
  FormatChoice choice_;
  std::atomic<bool> streaming_{false};
  std::shared_ptr<BufferPool> pool_;
  std::weak_ptr<BufferPool> previous_pool_;  // Alive while frames of a stopped stream exist.
  FrameAccounting accounting_;
};

// Capture devices have VIDEO_CAPTURE and STREAMING in their device capabilities.
bool IsStreamingCapture(const v4l2_capability& cap) {
  const uint32_t caps =
      (cap.capabilities & V4L2_CAP_DEVICE_CAPS) != 0 ? cap.device_caps : cap.capabilities;
  return (caps & V4L2_CAP_VIDEO_CAPTURE) != 0 && (caps & V4L2_CAP_STREAMING) != 0;
}

}  // namespace

V4l2Backend::V4l2Backend() : io_(SystemV4l2Io(true)), system_io_(true) {}
V4l2Backend::V4l2Backend(std::shared_ptr<V4l2Io> io) : io_(std::move(io)), system_io_(false) {}

Status V4l2Backend::Initialize(const std::map<std::string, std::string>& options) {
  std::optional<bool> libv4l;
  static const auto* table = &(*new io::OptionTable<std::optional<bool>>("v4l2 backend option"))
                                  .Enum(
                                      "libv4l", [](auto* o) { return o; }, io::ZeroOne<bool>(),
                                      "0 | 1: open devices through libv4l2 (format conversions)");
  PLUMB_RETURN_IF_ERROR(table->ReadMap(options, "backends.v4l2", &libv4l));
  if (libv4l && system_io_) io_ = SystemV4l2Io(*libv4l);
  return Status::Ok();
}

StatusOr<std::vector<DeviceInfo>> V4l2Backend::Enumerate() {
  std::vector<DeviceInfo> devices;
  for (const std::string& path : io_->ListDevices()) {
    const int fd = io_->Open(path, O_RDWR | O_NONBLOCK | O_CLOEXEC);
    if (fd < 0) {
      PLUMB_LOG(kDebug, kLogCategory) << "skipping " << path << ": " << ErrnoText(errno);
      continue;
    }
    v4l2_capability cap{};
    if (io_->Ioctl(fd, VIDIOC_QUERYCAP, &cap) == 0 && IsStreamingCapture(cap)) {
      DeviceInfo d;
      d.backend = "v4l2";
      d.id = path;
      d.model = reinterpret_cast<const char*>(cap.card);
      d.address = reinterpret_cast<const char*>(cap.bus_info);
      devices.push_back(std::move(d));
    }
    io_->Close(fd);
  }
  return devices;
}

StatusOr<std::unique_ptr<FrameSource>> V4l2Backend::Open(const std::string& device_id) {
  if (device_id.empty()) return InvalidArgument("v4l2: empty camera id");
  std::string path = device_id;
  if (std::all_of(device_id.begin(), device_id.end(),
                  [](char c) { return c >= '0' && c <= '9'; })) {
    path = "/dev/video" + device_id;
  } else if (device_id[0] != '/') {
    PLUMB_ASSIGN_OR_RETURN(std::vector<DeviceInfo> devices, Enumerate());
    path.clear();
    std::string known;
    for (const DeviceInfo& d : devices) {
      if (d.model == device_id || d.address == device_id) path = d.id;
      known += (known.empty() ? "" : ", ") + d.id + " (" + d.model + ")";
    }
    if (path.empty()) {
      return NotFound("no V4L2 device named '" + device_id +
                      "' (found: " + (known.empty() ? "none" : known) + ")");
    }
  }
  const int fd = io_->Open(path, O_RDWR | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) {
    const int e = errno;
    if (e == ENOENT || e == ENODEV || e == ENXIO) {
      return NotFound("no V4L2 device '" + device_id + "' (" + path + ": " + ErrnoText(e) + ")");
    }
    if (e == EACCES || e == EPERM) {
      return FailedPrecondition("camera '" + device_id + "': no permission to open " + path +
                                " (is the user in group 'video'?)");
    }
    if (e == ENOTTY) {
      return InvalidArgument("camera '" + device_id + "': " + path + " is not a V4L2 device (" +
                             ErrnoText(e) + ")");
    }
    return Unavailable("camera '" + device_id + "': cannot open " + path + ": " + ErrnoText(e));
  }
  v4l2_capability cap{};
  if (io_->Ioctl(fd, VIDIOC_QUERYCAP, &cap) != 0) {
    const int e = errno;
    io_->Close(fd);
    return InvalidArgument("camera '" + device_id + "': " + path +
                           " is not a V4L2 device (VIDIOC_QUERYCAP: " + ErrnoText(e) + ")");
  }
  if (!IsStreamingCapture(cap)) {
    io_->Close(fd);
    return Unimplemented("camera '" + device_id + "' (" + path +
                         ") is not a streaming video capture device");
  }
  DeviceInfo info;
  info.backend = "v4l2";
  info.id = device_id;
  info.model = reinterpret_cast<const char*>(cap.card);
  info.address = reinterpret_cast<const char*>(cap.bus_info);
  return std::unique_ptr<FrameSource>(new V4l2Source(io_, path, fd, std::move(info)));
}

}  // namespace plumb

PLUMB_REGISTER_BACKEND(v4l2, V4l2Backend)
