// SPDX-License-Identifier: Apache-2.0
// The fake V4L2 driver: device state, buffer queues and the ioctls a capture client uses.
#include "capture/v4l2/fake_v4l2_device.h"

#include <fcntl.h>
#include <linux/videodev2.h>
#include <sys/mman.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>

#include "capture/device_clock.h"

namespace plumb {
namespace {

constexpr uint32_t kOffsetStride = 1u << 24;  // mmap offset of buffer i = i * kOffsetStride.
constexpr int kExposureMax = 10000;           // 100 us units: 1 s.

int BytesPerPixelOf(uint32_t fourcc) {
  switch (fourcc) {
    case V4L2_PIX_FMT_YUYV:
    case V4L2_PIX_FMT_Y16:
      return 2;
    case V4L2_PIX_FMT_RGB24:
    case V4L2_PIX_FMT_BGR24:
      return 3;
    case V4L2_PIX_FMT_MJPEG:
      return 0;
    default:
      return 1;
  }
}

// An ioctl's failure: errno = e, -1.
int Fail(int e) {
  errno = e;
  return -1;
}

void DefaultPattern(uint32_t sequence, uint8_t* data, int width, int height, int stride, uint32_t) {
  for (int y = 0; y < height; ++y) {
    uint8_t* row = data + static_cast<size_t>(y) * stride;
    for (int x = 0; x < stride; ++x) row[x] = static_cast<uint8_t>(x + y + sequence);
  }
}

}  // namespace

struct FakeV4l2::Device {
  struct Buffer {
    enum class State { kDequeued, kQueued, kDone };
    std::vector<uint8_t> memory;
    State state = State::kDequeued;
    uint32_t bytesused = 0;
    uint32_t flags = 0;
    uint32_t sequence = 0;
    timeval timestamp{};
    int mapped = 0;
  };
  struct BufferSet {
    std::vector<Buffer> buffers;
    int Mapped() const {
      int n = 0;
      for (const Buffer& b : buffers) n += b.mapped;
      return n;
    }
  };

  FakeV4l2DeviceSpec spec;
  bool unplugged = false;
  v4l2_pix_format format{};
  double rate = 30.0;
  bool streaming = false;
  int owner_fd = -1;  // The file that allocated the buffers (the streaming owner).
  std::shared_ptr<BufferSet> set;
  std::deque<int> queued;
  std::deque<int> done;
  uint32_t next_sequence = 0;
  int64_t stream_start_ns = 0;
  FakeV4l2Painter painter;
  int drop_next = 0;
  bool corrupt_next = false;
  int64_t short_next = -1;
  int exposure_auto = V4L2_EXPOSURE_APERTURE_PRIORITY;
  int exposure = 100;
  int64_t last_exposure_end_ns = 0;
  int gain = 0;
  v4l2_rect crop{};
  std::condition_variable cv;

  void SetFormat(uint32_t fourcc, int width, int height) {
    format = v4l2_pix_format{};
    format.pixelformat = fourcc;
    format.width = static_cast<uint32_t>(width);
    format.height = static_cast<uint32_t>(height);
    format.field = V4L2_FIELD_NONE;
    format.colorspace = V4L2_COLORSPACE_SRGB;
    const int bpp = BytesPerPixelOf(fourcc);
    format.bytesperline = static_cast<uint32_t>(bpp * width);
    format.sizeimage =
        bpp > 0 ? format.bytesperline * format.height : static_cast<uint32_t>(width * height * 2);
  }
};

struct FakeV4l2::File {
  std::string path;
  int flags = 0;
};

FakeV4l2::FakeV4l2(std::vector<FakeV4l2DeviceSpec> devices) {
  for (FakeV4l2DeviceSpec& spec : devices) {
    if (spec.fourccs.empty()) spec.fourccs = {V4L2_PIX_FMT_GREY, V4L2_PIX_FMT_YUYV};
    if (spec.sizes.empty()) spec.sizes = {{640, 480}, {320, 240}};
    if (spec.frame_rates.empty()) spec.frame_rates = {30.0};
    auto d = std::make_unique<Device>();
    d->spec = spec;
    d->rate = spec.frame_rates.front();
    d->SetFormat(spec.fourccs.front(), spec.sizes.front().first, spec.sizes.front().second);
    d->crop = v4l2_rect{0, 0, static_cast<uint32_t>(spec.sizes.front().first),
                        static_cast<uint32_t>(spec.sizes.front().second)};
    devices_[spec.path] = std::move(d);
  }
}

FakeV4l2::~FakeV4l2() = default;

FakeV4l2::Device* FakeV4l2::FindDevice(const std::string& path) {
  auto it = devices_.find(path);
  return it == devices_.end() ? nullptr : it->second.get();
}

std::vector<std::string> FakeV4l2::ListDevices() {
  std::lock_guard<std::mutex> lock(mutex_);
  std::vector<std::string> paths;
  for (const auto& [path, d] : devices_) {
    if (!d->unplugged) paths.push_back(path);
  }
  return paths;
}

int FakeV4l2::Open(const std::string& path, int flags) {
  std::lock_guard<std::mutex> lock(mutex_);
  Device* d = FindDevice(path);
  if (d == nullptr || d->unplugged) {
    errno = ENOENT;
    return -1;
  }
  if ((flags & O_ACCMODE) != O_RDWR) {
    errno = EINVAL;  // Streaming I/O needs read-write access.
    return -1;
  }
  const int fd = next_fd_++;
  auto file = std::make_unique<File>();
  file->path = path;
  file->flags = flags;
  files_[fd] = std::move(file);
  return fd;
}

int FakeV4l2::Close(int fd) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = files_.find(fd);
  if (it == files_.end()) {
    errno = EBADF;
    return -1;
  }
  Device* d = FindDevice(it->second->path);
  if (d != nullptr && d->owner_fd == fd) {
    // Closing the owner stops streaming and releases the buffers; mappings keep their memory
    // alive (the mapping table holds the set) as the kernel keeps mapped pages.
    d->streaming = false;
    d->queued.clear();
    d->done.clear();
    d->set.reset();
    d->owner_fd = -1;
  }
  files_.erase(it);
  return 0;
}

bool FakeV4l2::ProduceLocked(Device* d, bool wait, int timeout_ms,
                             std::unique_lock<std::mutex>* lock) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(timeout_ms < 0 ? 3600000 : timeout_ms);
  while (true) {
    if (!d->done.empty()) return true;
    if (d->unplugged || !d->streaming) return false;
    if (d->spec.paced) {
      const int64_t period = static_cast<int64_t>(1e9 / d->rate);
      const int64_t due = d->stream_start_ns + static_cast<int64_t>(d->next_sequence) * period;
      const int64_t now = MonotonicNowNs();
      if (now < due) {
        if (!wait) return false;
        const auto until = std::min(
            deadline, std::chrono::steady_clock::now() + std::chrono::nanoseconds(due - now));
        d->cv.wait_until(*lock, until);
        if (std::chrono::steady_clock::now() >= deadline && d->done.empty()) return false;
        continue;
      }
      if (d->queued.empty()) {
        ++d->next_sequence;  // The frame came and found no buffer: lost.
        continue;
      }
    } else if (d->queued.empty()) {
      if (!wait) return false;
      if (d->cv.wait_until(*lock, deadline) == std::cv_status::timeout && d->queued.empty()) {
        return false;
      }
      continue;
    }
    // Fill the oldest queued buffer.
    d->next_sequence += static_cast<uint32_t>(d->drop_next);
    d->drop_next = 0;
    const int index = d->queued.front();
    d->queued.pop_front();
    Device::Buffer& b = d->set->buffers[index];
    const int w = static_cast<int>(d->format.width);
    const int h = static_cast<int>(d->format.height);
    const uint32_t seq = d->next_sequence++;
    FakeV4l2Painter painter = d->painter ? d->painter : FakeV4l2Painter(&DefaultPattern);
    if (d->format.pixelformat == V4L2_PIX_FMT_MJPEG) {
      cv::Mat bgr(h, w, CV_8UC3);
      painter(seq, bgr.data, w, h, static_cast<int>(bgr.step), V4L2_PIX_FMT_MJPEG);
      std::vector<uint8_t> jpeg;
      cv::imencode(".jpg", bgr, jpeg, {cv::IMWRITE_JPEG_QUALITY, 95});
      const size_t n = std::min(jpeg.size(), b.memory.size());
      std::memcpy(b.memory.data(), jpeg.data(), n);
      b.bytesused = static_cast<uint32_t>(n);
    } else {
      painter(seq, b.memory.data(), w, h, static_cast<int>(d->format.bytesperline),
              d->format.pixelformat);
      b.bytesused = d->format.sizeimage;
    }
    if (d->short_next >= 0) {
      b.bytesused = static_cast<uint32_t>(d->short_next);
      d->short_next = -1;
    }
    b.flags = (d->spec.start_of_exposure_timestamps ? V4L2_BUF_FLAG_TSTAMP_SRC_SOE
                                                    : V4L2_BUF_FLAG_TSTAMP_SRC_EOF) |
              (d->spec.monotonic_timestamps ? V4L2_BUF_FLAG_TIMESTAMP_MONOTONIC
                                            : V4L2_BUF_FLAG_TIMESTAMP_UNKNOWN);
    if (d->corrupt_next) {
      b.flags |= V4L2_BUF_FLAG_ERROR;
      d->corrupt_next = false;
    }
    b.sequence = seq;
    d->last_exposure_end_ns = MonotonicNowNs();
    const int64_t exposure_ns = d->spec.has_exposure ? int64_t{d->exposure} * 100'000 : 0;
    const int64_t t = !d->spec.monotonic_timestamps          ? 0
                      : d->spec.start_of_exposure_timestamps ? d->last_exposure_end_ns - exposure_ns
                                                             : d->last_exposure_end_ns;
    b.timestamp.tv_sec = static_cast<time_t>(t / 1'000'000'000);
    b.timestamp.tv_usec = static_cast<suseconds_t>((t % 1'000'000'000) / 1000);
    b.state = Device::Buffer::State::kDone;
    d->done.push_back(index);
    return true;
  }
}

int FakeV4l2::Ioctl(int fd, unsigned long request, void* arg) {
  std::unique_lock<std::mutex> lock(mutex_);
  auto it = files_.find(fd);
  if (it == files_.end()) {
    errno = EBADF;
    return -1;
  }
  File* file = it->second.get();
  Device* d = FindDevice(file->path);
  if (d == nullptr || d->unplugged) {
    errno = ENODEV;
    return -1;
  }
  if (request == VIDIOC_DQBUF) {
    auto* buf = static_cast<v4l2_buffer*>(arg);
    if (buf->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || buf->memory != V4L2_MEMORY_MMAP) {
      errno = EINVAL;
      return -1;
    }
    if (d->owner_fd != fd) {
      errno = EBUSY;
      return -1;
    }
    if (!d->streaming) {
      errno = EINVAL;
      return -1;
    }
    const bool blocking = (file->flags & O_NONBLOCK) == 0;
    if (!ProduceLocked(d, blocking, -1, &lock)) {
      errno = d->unplugged ? ENODEV : (blocking ? EINVAL : EAGAIN);
      return -1;
    }
    const int index = d->done.front();
    d->done.pop_front();
    Device::Buffer& b = d->set->buffers[index];
    b.state = Device::Buffer::State::kDequeued;
    const uint32_t type = buf->type;
    std::memset(buf, 0, sizeof(*buf));
    buf->type = type;
    buf->memory = V4L2_MEMORY_MMAP;
    buf->index = static_cast<uint32_t>(index);
    buf->bytesused = b.bytesused;
    buf->flags = b.flags | (b.mapped > 0 ? V4L2_BUF_FLAG_MAPPED : 0);
    buf->field = V4L2_FIELD_NONE;
    buf->timestamp = b.timestamp;
    buf->sequence = b.sequence;
    buf->length = static_cast<uint32_t>(b.memory.size());
    buf->m.offset = static_cast<uint32_t>(index) * kOffsetStride;
    return 0;
  }
  return IoctlLocked(file, d, request, arg);
}

int FakeV4l2::IoctlLocked(File* file, Device* d, unsigned long request, void* arg) {
  const int fd = [&] {
    for (const auto& [k, v] : files_) {
      if (v.get() == file) return k;
    }
    return -1;
  }();
  switch (request) {
    case VIDIOC_QUERYCAP:
      return QueryCapability(d, arg);
    case VIDIOC_ENUM_FMT:
      return EnumerateFormat(d, arg);
    case VIDIOC_G_FMT:
      return GetFormat(d, arg);
    case VIDIOC_S_FMT:
    case VIDIOC_TRY_FMT:
      return SetFormat(d, request, arg);
    case VIDIOC_REQBUFS:
      return RequestBuffers(d, fd, arg);
    case VIDIOC_QUERYBUF:
    case VIDIOC_QBUF:
      return QueueOrQueryBuffer(d, fd, request, arg);
    case VIDIOC_STREAMON:
    case VIDIOC_STREAMOFF:
      return StreamOnOff(d, fd, request, arg);
    case VIDIOC_G_PARM:
    case VIDIOC_S_PARM:
      return StreamParameters(d, request, arg);
    case VIDIOC_QUERYCTRL:
      return QueryControl(d, arg);
    case VIDIOC_G_CTRL:
    case VIDIOC_S_CTRL:
      return Control(d, request, arg);
    case VIDIOC_G_SELECTION:
    case VIDIOC_S_SELECTION:
      return Selection(d, request, arg);
    default:
      return Fail(ENOTTY);
  }
}

int FakeV4l2::QueryCapability(Device* d, void* arg) {
  const FakeV4l2DeviceSpec& spec = d->spec;
  auto* cap = static_cast<v4l2_capability*>(arg);
  std::memset(cap, 0, sizeof(*cap));
  std::strncpy(reinterpret_cast<char*>(cap->driver), "plumb-fake", sizeof(cap->driver) - 1);
  std::strncpy(reinterpret_cast<char*>(cap->card), spec.card.c_str(), sizeof(cap->card) - 1);
  std::strncpy(reinterpret_cast<char*>(cap->bus_info), spec.bus_info.c_str(),
               sizeof(cap->bus_info) - 1);
  cap->version = (6u << 16) | (1u << 8);  // KERNEL_VERSION(6, 1, 0).
  cap->device_caps =
      (spec.capture ? V4L2_CAP_VIDEO_CAPTURE : V4L2_CAP_META_CAPTURE) | V4L2_CAP_STREAMING;
  cap->capabilities = cap->device_caps | V4L2_CAP_DEVICE_CAPS;
  return 0;
}

int FakeV4l2::EnumerateFormat(Device* d, void* arg) {
  const FakeV4l2DeviceSpec& spec = d->spec;
  auto* f = static_cast<v4l2_fmtdesc*>(arg);
  if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || !spec.capture) return Fail(EINVAL);
  if (f->index >= spec.fourccs.size()) return Fail(EINVAL);  // The end of the list.
  const uint32_t index = f->index;
  std::memset(f, 0, sizeof(*f));
  f->index = index;
  f->type = V4L2_BUF_TYPE_VIDEO_CAPTURE;
  f->pixelformat = spec.fourccs[index];
  f->flags = spec.fourccs[index] == V4L2_PIX_FMT_MJPEG ? V4L2_FMT_FLAG_COMPRESSED : 0;
  const std::string name = FourccName(spec.fourccs[index]);
  std::strncpy(reinterpret_cast<char*>(f->description), name.c_str(), sizeof(f->description) - 1);
  return 0;
}

int FakeV4l2::GetFormat(Device* d, void* arg) {
  const FakeV4l2DeviceSpec& spec = d->spec;
  auto* f = static_cast<v4l2_format*>(arg);
  if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || !spec.capture) return Fail(EINVAL);
  f->fmt.pix = d->format;
  return 0;
}

int FakeV4l2::SetFormat(Device* d, unsigned long request, void* arg) {
  const FakeV4l2DeviceSpec& spec = d->spec;
  auto* f = static_cast<v4l2_format*>(arg);
  if (f->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || !spec.capture) return Fail(EINVAL);
  if (request == VIDIOC_S_FMT && (d->streaming || d->set != nullptr)) return Fail(EBUSY);
  // Like a driver: an unsupported format is replaced, a size rounded to the nearest offered.
  uint32_t fourcc = f->fmt.pix.pixelformat;
  if (std::find(spec.fourccs.begin(), spec.fourccs.end(), fourcc) == spec.fourccs.end()) {
    fourcc = spec.fourccs.front();
  }
  const int64_t want_w = f->fmt.pix.width;
  const int64_t want_h = f->fmt.pix.height;
  std::pair<int, int> best = spec.sizes.front();
  int64_t best_d = INT64_MAX;
  for (const auto& s : spec.sizes) {
    const int64_t dist = std::llabs(s.first - want_w) + std::llabs(s.second - want_h);
    if (dist < best_d) {
      best_d = dist;
      best = s;
    }
  }
  Device probe;
  probe.SetFormat(fourcc, best.first, best.second);
  f->fmt.pix = probe.format;
  if (request == VIDIOC_S_FMT) d->format = probe.format;
  return 0;
}

int FakeV4l2::RequestBuffers(Device* d, int fd, void* arg) {
  const FakeV4l2DeviceSpec& spec = d->spec;
  auto* r = static_cast<v4l2_requestbuffers*>(arg);
  if (r->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || r->memory != V4L2_MEMORY_MMAP) {
    return Fail(EINVAL);
  }
  if (d->owner_fd >= 0 && d->owner_fd != fd) return Fail(EBUSY);
  if (d->streaming) return Fail(EBUSY);
  if (d->set != nullptr && d->set->Mapped() > 0) return Fail(EBUSY);
  d->queued.clear();
  d->done.clear();
  d->set.reset();
  if (r->count == 0) {
    d->owner_fd = -1;
    return 0;
  }
  const uint32_t n = std::min<uint32_t>(r->count, static_cast<uint32_t>(spec.max_buffers));
  d->set = std::make_shared<Device::BufferSet>();
  d->set->buffers.resize(n);
  for (auto& b : d->set->buffers) b.memory.assign(d->format.sizeimage, 0);
  d->owner_fd = fd;
  r->count = n;
  r->capabilities = V4L2_BUF_CAP_SUPPORTS_MMAP;
  return 0;
}

int FakeV4l2::QueueOrQueryBuffer(Device* d, int fd, unsigned long request, void* arg) {
  auto* buf = static_cast<v4l2_buffer*>(arg);
  if (buf->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || buf->memory != V4L2_MEMORY_MMAP) {
    return Fail(EINVAL);
  }
  if (d->set == nullptr || buf->index >= d->set->buffers.size()) return Fail(EINVAL);
  if (d->owner_fd != fd) return Fail(EBUSY);
  Device::Buffer& b = d->set->buffers[buf->index];
  if (request == VIDIOC_QBUF) {
    if (b.state != Device::Buffer::State::kDequeued) return Fail(EINVAL);
    b.state = Device::Buffer::State::kQueued;
    d->queued.push_back(static_cast<int>(buf->index));
    d->cv.notify_all();
  }
  buf->length = static_cast<uint32_t>(b.memory.size());
  buf->m.offset = buf->index * kOffsetStride;
  buf->flags = (b.mapped > 0 ? V4L2_BUF_FLAG_MAPPED : 0) |
               (b.state == Device::Buffer::State::kQueued ? V4L2_BUF_FLAG_QUEUED : 0) |
               (b.state == Device::Buffer::State::kDone ? V4L2_BUF_FLAG_DONE : 0);
  return 0;
}

int FakeV4l2::StreamOnOff(Device* d, int fd, unsigned long request, void* arg) {
  const int type = *static_cast<int*>(arg);
  if (type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Fail(EINVAL);
  if (d->owner_fd != fd) return Fail(EBUSY);
  if (request == VIDIOC_STREAMON) {
    if (d->set == nullptr || d->set->buffers.empty()) return Fail(EINVAL);
    if (!d->streaming) {
      d->streaming = true;
      d->next_sequence = 0;
      d->stream_start_ns = MonotonicNowNs();
    }
    return 0;
  }
  // STREAMOFF: every buffer goes back to the dequeued state, queued frames are discarded.
  d->streaming = false;
  d->queued.clear();
  d->done.clear();
  if (d->set != nullptr) {
    for (auto& b : d->set->buffers) b.state = Device::Buffer::State::kDequeued;
  }
  d->cv.notify_all();
  return 0;
}

int FakeV4l2::StreamParameters(Device* d, unsigned long request, void* arg) {
  const FakeV4l2DeviceSpec& spec = d->spec;
  auto* p = static_cast<v4l2_streamparm*>(arg);
  if (p->type != V4L2_BUF_TYPE_VIDEO_CAPTURE) return Fail(EINVAL);
  if (!spec.has_timeperframe) {
    if (request == VIDIOC_S_PARM) return Fail(ENOTTY);
    std::memset(&p->parm, 0, sizeof(p->parm));
    return 0;
  }
  if (request == VIDIOC_S_PARM) {
    if (d->streaming) return Fail(EBUSY);
    const v4l2_fract t = p->parm.capture.timeperframe;
    if (t.numerator > 0 && t.denominator > 0) {
      const double want = static_cast<double>(t.denominator) / t.numerator;
      double best = spec.frame_rates.front();
      for (double r : spec.frame_rates) {
        if (std::abs(r - want) < std::abs(best - want)) best = r;
      }
      d->rate = best;
    }
  }
  std::memset(&p->parm, 0, sizeof(p->parm));
  p->parm.capture.capability = V4L2_CAP_TIMEPERFRAME;
  p->parm.capture.timeperframe.numerator = 1000;
  p->parm.capture.timeperframe.denominator = static_cast<uint32_t>(std::lround(d->rate * 1000));
  return 0;
}

int FakeV4l2::QueryControl(Device* d, void* arg) {
  const FakeV4l2DeviceSpec& spec = d->spec;
  auto* q = static_cast<v4l2_queryctrl*>(arg);
  const uint32_t id = q->id;
  std::memset(q, 0, sizeof(*q));
  q->id = id;
  if (id == V4L2_CID_EXPOSURE_AUTO && spec.has_exposure) {
    q->type = V4L2_CTRL_TYPE_MENU;
    q->minimum = 0;
    q->maximum = 3;
    q->default_value = V4L2_EXPOSURE_APERTURE_PRIORITY;
  } else if (id == V4L2_CID_EXPOSURE_ABSOLUTE && spec.has_exposure) {
    q->type = V4L2_CTRL_TYPE_INTEGER;
    q->minimum = 1;
    q->maximum = kExposureMax;
    q->step = 1;
    q->default_value = 100;
  } else if (id == V4L2_CID_GAIN && spec.has_gain) {
    q->type = V4L2_CTRL_TYPE_INTEGER;
    q->minimum = 0;
    q->maximum = 100;
    q->step = 1;
  } else {
    return Fail(EINVAL);
  }
  return 0;
}

int FakeV4l2::Control(Device* d, unsigned long request, void* arg) {
  const FakeV4l2DeviceSpec& spec = d->spec;
  auto* c = static_cast<v4l2_control*>(arg);
  int* target = nullptr;
  int lo = 0, hi = 0;
  if (c->id == V4L2_CID_EXPOSURE_AUTO && spec.has_exposure) {
    target = &d->exposure_auto;
    hi = 3;
  } else if (c->id == V4L2_CID_EXPOSURE_ABSOLUTE && spec.has_exposure) {
    target = &d->exposure;
    lo = 1;
    hi = kExposureMax;
  } else if (c->id == V4L2_CID_GAIN && spec.has_gain) {
    target = &d->gain;
    hi = 100;
  }
  if (target == nullptr) return Fail(EINVAL);
  if (request == VIDIOC_G_CTRL) {
    c->value = *target;
    return 0;
  }
  if (c->value < lo || c->value > hi) return Fail(ERANGE);
  *target = c->value;
  return 0;
}

int FakeV4l2::Selection(Device* d, unsigned long request, void* arg) {
  const FakeV4l2DeviceSpec& spec = d->spec;
  if (!spec.has_crop) return Fail(ENOTTY);
  auto* s = static_cast<v4l2_selection*>(arg);
  if (s->type != V4L2_BUF_TYPE_VIDEO_CAPTURE || s->target != V4L2_SEL_TGT_CROP) {
    return Fail(EINVAL);
  }
  if (request == VIDIOC_S_SELECTION) {
    if (d->streaming) return Fail(EBUSY);
    const auto& sensor = spec.sizes.front();
    v4l2_rect r = s->r;
    r.left = std::clamp<int32_t>(r.left, 0, sensor.first - 1);
    r.top = std::clamp<int32_t>(r.top, 0, sensor.second - 1);
    r.width = std::min<uint32_t>(r.width, sensor.first - r.left);
    r.height = std::min<uint32_t>(r.height, sensor.second - r.top);
    d->crop = r;
  }
  s->r = d->crop;
  return 0;
}

void* FakeV4l2::Mmap(size_t length, int prot, int flags, int fd, off_t offset) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = files_.find(fd);
  if (it == files_.end()) {
    errno = EBADF;
    return MAP_FAILED;
  }
  Device* d = FindDevice(it->second->path);
  if (d == nullptr || d->unplugged) {
    errno = ENODEV;
    return MAP_FAILED;
  }
  if ((flags & MAP_SHARED) == 0 || d->set == nullptr || offset % kOffsetStride != 0) {
    errno = EINVAL;
    return MAP_FAILED;
  }
  const size_t index = static_cast<size_t>(offset / kOffsetStride);
  if (index >= d->set->buffers.size() || length > d->set->buffers[index].memory.size()) {
    errno = EINVAL;
    return MAP_FAILED;
  }
  Device::Buffer& b = d->set->buffers[index];
  ++b.mapped;
  mappings_[b.memory.data()] = Mapping{d->set, &b};
  return b.memory.data();
}

int FakeV4l2::Munmap(void* address, size_t length) {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = mappings_.find(address);
  if (it == mappings_.end()) {
    errno = EINVAL;
    return -1;
  }
  --static_cast<Device::Buffer*>(it->second.buffer)->mapped;
  mappings_.erase(it);
  return 0;
}

int FakeV4l2::Poll(pollfd* fds, nfds_t count, int timeout_ms) {
  std::unique_lock<std::mutex> lock(mutex_);
  int ready = 0;
  for (nfds_t i = 0; i < count; ++i) {
    fds[i].revents = 0;
    auto it = files_.find(fds[i].fd);
    if (it == files_.end()) {
      fds[i].revents = POLLNVAL;
      ++ready;
      continue;
    }
    Device* d = FindDevice(it->second->path);
    if (d == nullptr || d->unplugged) {
      fds[i].revents = POLLERR | POLLHUP;
      ++ready;
      continue;
    }
    if (!d->streaming) {
      fds[i].revents = POLLERR;
      ++ready;
      continue;
    }
    if (ProduceLocked(d, count == 1 && timeout_ms != 0, timeout_ms, &lock)) {
      fds[i].revents = fds[i].events & (POLLIN | POLLRDNORM);
      ++ready;
    } else if (d->unplugged) {
      fds[i].revents = POLLERR | POLLHUP;
      ++ready;
    }
  }
  return ready;
}

void FakeV4l2::SetPainter(const std::string& path, FakeV4l2Painter painter) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (Device* d = FindDevice(path)) d->painter = std::move(painter);
}

void FakeV4l2::DropFrames(const std::string& path, int n) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (Device* d = FindDevice(path)) d->drop_next += n;
}

void FakeV4l2::CorruptNextFrame(const std::string& path) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (Device* d = FindDevice(path)) d->corrupt_next = true;
}

void FakeV4l2::ShortNextFrame(const std::string& path, uint32_t bytes) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (Device* d = FindDevice(path)) d->short_next = bytes;
}

void FakeV4l2::Unplug(const std::string& path) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (Device* d = FindDevice(path)) {
    d->unplugged = true;
    d->streaming = false;
    d->cv.notify_all();
  }
}

int FakeV4l2::OpenFileCount() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(files_.size());
}

int FakeV4l2::MappedBufferCount() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return static_cast<int>(mappings_.size());
}

int FakeV4l2::QueuedBufferCount(const std::string& path) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = devices_.find(path);
  return it == devices_.end() ? 0 : static_cast<int>(it->second->queued.size());
}

int64_t FakeV4l2::LastExposureEndNs(const std::string& path) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = devices_.find(path);
  return it == devices_.end() ? 0 : it->second->last_exposure_end_ns;
}

int FakeV4l2::ExposureUnits(const std::string& path) const {
  std::lock_guard<std::mutex> lock(mutex_);
  auto it = devices_.find(path);
  return it == devices_.end() ? 0 : it->second->exposure;
}

}  // namespace plumb
