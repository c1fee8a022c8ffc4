// SPDX-License-Identifier: Apache-2.0
// The in-process GigE Vision camera emulator and the private loopback network for it.
#include "capture/aravis/fake_gige_camera.h"

#include <arpa/inet.h>
#include <arv.h>
#include <fcntl.h>
#include <net/if.h>
#include <netinet/in.h>
#include <sched.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstring>
#include <string>

namespace plumb {

struct FakeGigeCameraFill {
  static void Fill(ArvBuffer* buffer, void* user_data, guint32 exposure_us, guint32 gain,
                   ArvPixelFormat arv_format) {
    auto* self = static_cast<FakeGigeCamera*>(user_data);
    if (buffer == nullptr) return;
    PixelFormat format = PixelFormat::kMono8;
    switch (arv_format) {
      case ARV_PIXEL_FORMAT_MONO_8:
        format = PixelFormat::kMono8;
        break;
      case ARV_PIXEL_FORMAT_MONO_16:
        format = PixelFormat::kMono16;
        break;
      case ARV_PIXEL_FORMAT_RGB_8_PACKED:
        format = PixelFormat::kRgb8;
        break;
      case ARV_PIXEL_FORMAT_BAYER_RG_8:
        format = PixelFormat::kBayerRggb8;
        break;
      default:
        format = PixelFormat::kMono8;  // Bayer BG/GB/GR: one byte per pixel too.
    }
    const int width = arv_buffer_get_image_width(buffer);
    const int height = arv_buffer_get_image_height(buffer);
    size_t size = 0;
    auto* data = static_cast<uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, &size)));
    if (data == nullptr || width <= 0 || height <= 0) return;
    const int stride = width * BytesPerPixel(format);
    // The emulator allocates width x height x bytes-per-pixel of the format; never write more.
    ArvFakeCamera* fake = arv_gv_fake_camera_get_fake_camera(self->camera_);
    const size_t capacity = fake != nullptr ? arv_fake_camera_get_payload(fake) : 0;
    const int rows = static_cast<int>(std::min<size_t>(height, capacity / stride));
    const uint64_t frame_id = arv_buffer_get_frame_id(buffer);
    const int64_t timestamp = static_cast<int64_t>(arv_buffer_get_timestamp(buffer));
    std::lock_guard<std::mutex> lock(self->painter_mutex_);
    if (self->painter_) {
      self->painter_(frame_id, timestamp, data, width, rows, stride, format);
    } else {
      for (int y = 0; y < rows; ++y) {
        uint8_t* row = data + static_cast<size_t>(y) * stride;
        for (int x = 0; x < stride; ++x) row[x] = static_cast<uint8_t>((x + y + frame_id) & 0xff);
      }
    }
    ++self->frames_painted_;
  }
};

Status FakeGigeCameraOptions::Check() const {
  in_addr a{};
  if (inet_pton(AF_INET, address.c_str(), &a) != 1) {
    return InvalidArgument("fake GigE camera address '" + address + "' is not an IPv4 address");
  }
  if (serial.empty() || serial.size() >= 16) {
    return InvalidArgument("fake GigE camera serial '" + serial + "' must have 1 to 15 characters");
  }
  if (!(lost_packet_ratio >= 0.0 && lost_packet_ratio <= 1.0)) {
    return InvalidArgument("fake GigE camera lost_packet_ratio must be within 0..1");
  }
  return Status::Ok();
}

StatusOr<std::unique_ptr<FakeGigeCamera>> FakeGigeCamera::Create(
    const FakeGigeCameraOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  std::unique_ptr<FakeGigeCamera> camera(new FakeGigeCamera(options));
  camera->camera_ = arv_gv_fake_camera_new(options.address.c_str(), options.serial.c_str());
  if (camera->camera_ == nullptr || !arv_gv_fake_camera_is_running(camera->camera_)) {
    if (camera->camera_ != nullptr) g_object_unref(camera->camera_);
    camera->camera_ = nullptr;
    return Unavailable("cannot serve a fake GigE camera on " + options.address +
                       " (not a local address, or port 3956 is taken)");
  }
  camera->SetLostPacketRatio(options.lost_packet_ratio);
  // In trigger mode the emulator looks for a trigger at this rate (25 Hz by default, which would
  // delay a triggered frame by up to 40 ms): look every millisecond.
  arv_fake_camera_set_trigger_frequency(arv_gv_fake_camera_get_fake_camera(camera->camera_),
                                        1000.0);
  arv_fake_camera_set_fill_pattern(arv_gv_fake_camera_get_fake_camera(camera->camera_),
                                   &FakeGigeCameraFill::Fill, camera.get());
  return camera;
}

FakeGigeCamera::~FakeGigeCamera() { Disconnect(); }

void FakeGigeCamera::SetPainter(FakeFramePainter painter) {
  std::lock_guard<std::mutex> lock(painter_mutex_);
  painter_ = std::move(painter);
}

void FakeGigeCamera::SetTriggerFrequency(double hz) {
  if (camera_ == nullptr) return;
  line_period_ns_ = hz > 0 ? static_cast<int64_t>(1e9 / hz) : 0;
  if (hz > 0) {
    arv_fake_camera_set_trigger_frequency(arv_gv_fake_camera_get_fake_camera(camera_), hz);
  }
  if (line_thread_.joinable() || hz <= 0) return;
  ArvFakeCamera* fake = arv_gv_fake_camera_get_fake_camera(camera_);
  line_thread_ = std::thread([this, fake] {
    constexpr guint32 kTriggerMode = ARV_FAKE_CAMERA_REGISTER_TRIGGER_MODE;
    constexpr guint32 kTriggerSource = ARV_FAKE_CAMERA_REGISTER_TRIGGER_SOURCE;
    constexpr guint32 kTriggerSoftware = ARV_FAKE_CAMERA_REGISTER_TRIGGER_SOFTWARE;
    auto next = std::chrono::steady_clock::now();
    while (!line_stop_) {
      const int64_t period = line_period_ns_;
      if (period <= 0) {
        std::this_thread::sleep_for(std::chrono::milliseconds(10));
        next = std::chrono::steady_clock::now();
        continue;
      }
      next += std::chrono::nanoseconds(period);
      std::this_thread::sleep_until(next);
      guint32 mode = 0, source = 0;
      arv_fake_camera_read_register(fake, kTriggerMode, &mode);
      arv_fake_camera_read_register(fake, kTriggerSource, &source);
      if (mode != 1 || source != 0) continue;  // Not waiting for Line0.
      arv_fake_camera_write_register(fake, kTriggerSource, 1);
      arv_fake_camera_write_register(fake, kTriggerSoftware, 1);
      bool taken = false;
      for (int i = 0; i < 2000 && !line_stop_; ++i) {  // The emulator acknowledges the pulse.
        guint32 pending = 0;
        arv_fake_camera_read_register(fake, kTriggerSoftware, &pending);
        if (pending == 0) {
          taken = true;
          break;
        }
        std::this_thread::sleep_for(std::chrono::microseconds(50));
      }
      if (!taken) arv_fake_camera_write_register(fake, kTriggerSoftware, 0);  // Withdrawn.
      arv_fake_camera_write_register(fake, kTriggerSource, 0);
      if (taken) ++trigger_pulses_;
    }
  });
}

void FakeGigeCamera::SetLostPacketRatio(double ratio) {
  if (camera_ != nullptr) g_object_set(camera_, "gvsp-lost-ratio", ratio, nullptr);
}

void FakeGigeCamera::Disconnect() {
  if (camera_ == nullptr) return;
  line_stop_ = true;
  if (line_thread_.joinable()) line_thread_.join();
  g_object_unref(camera_);  // Joins the emulator's thread and closes its sockets.
  camera_ = nullptr;
}

namespace {

Status WriteFile(const char* path, const std::string& text) {
  const int fd = open(path, O_WRONLY | O_CLOEXEC);
  if (fd < 0) {
    return FailedPrecondition(std::string("cannot open ") + path + ": " + strerror(errno));
  }
  const ssize_t n = write(fd, text.data(), text.size());
  const int err = errno;
  close(fd);
  if (n != static_cast<ssize_t>(text.size())) {
    return FailedPrecondition(std::string("cannot write ") + path + ": " + strerror(err));
  }
  return Status::Ok();
}

Status ConfigureLoopback(int extra_addresses) {
  const int fd = socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return FailedPrecondition(std::string("socket: ") + strerror(errno));
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, "lo", IFNAMSIZ - 1);
  Status status = Status::Ok();
  if (ioctl(fd, SIOCGIFFLAGS, &ifr) != 0) {
    status = FailedPrecondition(std::string("SIOCGIFFLAGS lo: ") + strerror(errno));
  } else {
    ifr.ifr_flags |= IFF_UP | IFF_RUNNING | IFF_MULTICAST;
    if (ioctl(fd, SIOCSIFFLAGS, &ifr) != 0) {
      status = FailedPrecondition(std::string("cannot bring lo up: ") + strerror(errno));
    }
  }
  for (int k = 0; k < extra_addresses && status.ok(); ++k) {
    ifreq alias{};
    const std::string name = "lo:" + std::to_string(k + 2);
    std::strncpy(alias.ifr_name, name.c_str(), IFNAMSIZ - 1);
    auto* sin = reinterpret_cast<sockaddr_in*>(&alias.ifr_addr);
    sin->sin_family = AF_INET;
    sin->sin_addr.s_addr = htonl((127u << 24) | static_cast<uint32_t>(k + 2));
    if (ioctl(fd, SIOCSIFADDR, &alias) != 0) {
      status = FailedPrecondition("cannot add 127.0.0." + std::to_string(k + 2) +
                                  " to lo: " + strerror(errno));
      break;
    }
    auto* mask = reinterpret_cast<sockaddr_in*>(&alias.ifr_netmask);
    mask->sin_family = AF_INET;
    mask->sin_addr.s_addr = htonl(0xff000000u);
    ioctl(fd, SIOCSIFNETMASK, &alias);
  }
  close(fd);
  return status;
}

}  // namespace

Status EnterPrivateLoopbackNetwork(int extra_addresses) {
  static std::mutex mutex;
  static bool entered = false;
  static Status result = Status::Ok();
  std::lock_guard<std::mutex> lock(mutex);
  if (entered) return result;
  entered = true;
  if (geteuid() == 0) {
    if (unshare(CLONE_NEWNET) != 0) {
      result = FailedPrecondition(std::string("unshare(CLONE_NEWNET) refused: ") + strerror(errno));
      return result;
    }
  } else {
    const uid_t uid = geteuid();
    const gid_t gid = getegid();
    if (unshare(CLONE_NEWUSER | CLONE_NEWNET) != 0) {
      result = FailedPrecondition(
          std::string("neither root nor allowed a user namespace (unshare -rn): ") +
          strerror(errno));
      return result;
    }
    (void)WriteFile("/proc/self/setgroups", "deny");
    Status s = WriteFile("/proc/self/uid_map", "0 " + std::to_string(uid) + " 1");
    if (s.ok()) s = WriteFile("/proc/self/gid_map", "0 " + std::to_string(gid) + " 1");
    if (!s.ok()) {
      result = s;
      return result;
    }
  }
  result = ConfigureLoopback(extra_addresses);
  return result;
}

}  // namespace plumb
