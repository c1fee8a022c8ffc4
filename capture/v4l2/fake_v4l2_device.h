// SPDX-License-Identifier: Apache-2.0
// A fake V4L2 capture driver behind the V4l2Io seam, for tests and benchmarks of the V4L2 backend
// on machines without /dev/video. It follows the kernel's rules (Documentation/userspace-api/
// media/v4l): QUERYCAP, ENUM_FMT ending in EINVAL, S_FMT adjusting what it cannot do, REQBUFS /
// QUERYBUF / mmap / QBUF / DQBUF with the buffer states (dequeued, queued, done), EINVAL for a
// buffer queued twice, EAGAIN on a non-blocking DQBUF with nothing done, EBUSY when formats change
// under allocated buffers, S_PARM with the nearest supported interval, controls with ERANGE,
// sequence numbers that skip the frames the driver had no buffer for, monotonic timestamps, and
// ENODEV (POLLERR | POLLHUP on poll) once unplugged. It models a driver without libv4l's format
// emulation. Thread-safe.
#pragma once

#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <utility>
#include <vector>

#include "capture/v4l2/v4l2_io.h"

namespace plumb {

struct FakeV4l2DeviceSpec {
  std::string path = "/dev/video0";
  std::string card = "Fake V4L2 camera";
  std::string bus_info = "platform:fake-v4l2-0";
  std::vector<uint32_t> fourccs;           // Offered formats; empty = GREY and YUYV.
  std::vector<std::pair<int, int>> sizes;  // Discrete frame sizes; empty = 640x480, 320x240.
  std::vector<double> frame_rates = {30.0, 15.0};  // Discrete rates, Hz (first = default).
  bool has_timeperframe = true;                    // V4L2_CAP_TIMEPERFRAME.
  bool has_crop = false;                           // VIDIOC_S_SELECTION on the crop target.
  bool has_exposure = true;                        // EXPOSURE_AUTO + EXPOSURE_ABSOLUTE (100 us).
  bool has_gain = true;                            // GAIN, 0..100.
  bool capture = true;                             // V4L2_CAP_VIDEO_CAPTURE (false: a meta node).
  bool monotonic_timestamps = true;                // Else V4L2_BUF_FLAG_TIMESTAMP_UNKNOWN.
  // Stamps at the start of the exposure (V4L2_BUF_FLAG_TSTAMP_SRC_SOE: the frame's end minus the
  // exposure time) instead of the end of the frame (TSTAMP_SRC_EOF).
  bool start_of_exposure_timestamps = false;
  // Frames come at the frame rate of the wall clock (poll() waits for them, frames due while no
  // buffer is queued are lost); otherwise a frame is ready whenever a buffer is queued.
  bool paced = false;
  int max_buffers = 32;
};

// Paints frame `sequence` into `data` (rows of `stride` bytes) as `fourcc`. For MJPEG the painter
// receives a BGR image of the frame size (stride = 3 * width) that the fake then encodes.
using FakeV4l2Painter = std::function<void(uint32_t sequence, uint8_t* data, int width, int height,
                                           int stride, uint32_t fourcc)>;

class FakeV4l2 : public V4l2Io {
 public:
  explicit FakeV4l2(std::vector<FakeV4l2DeviceSpec> devices);
  ~FakeV4l2() override;

  // V4l2Io.
  std::vector<std::string> ListDevices() override;
  int Open(const std::string& path, int flags) override;
  int Close(int fd) override;
  int Ioctl(int fd, unsigned long request, void* arg) override;
  void* Mmap(size_t length, int prot, int flags, int fd, off_t offset) override;
  int Munmap(void* address, size_t length) override;
  int Poll(pollfd* fds, nfds_t count, int timeout_ms) override;

  // Scripting, per device path.
  void SetPainter(const std::string& path, FakeV4l2Painter painter);
  // The next `n` frames are lost inside the driver: the sequence number skips them.
  void DropFrames(const std::string& path, int n);
  // The next frame is flagged V4L2_BUF_FLAG_ERROR (damaged in transfer).
  void CorruptNextFrame(const std::string& path);
  // The next frame reports only `bytes` bytes used.
  void ShortNextFrame(const std::string& path, uint32_t bytes);
  // The device goes away: every call on its open files fails with ENODEV, opening gives ENOENT.
  void Unplug(const std::string& path);

  // Introspection for tests. The end of the exposure of the last frame produced (CLOCK_MONOTONIC
  // ns; what an EOF stamp says), and the exposure control's value (100 us units).
  int64_t LastExposureEndNs(const std::string& path) const;
  int ExposureUnits(const std::string& path) const;
  int OpenFileCount() const;
  int MappedBufferCount() const;
  int QueuedBufferCount(const std::string& path) const;

 private:
  struct Device;
  struct File;
  int IoctlLocked(File* file, Device* d, unsigned long request, void* arg);
  // One per request kind (IoctlLocked dispatches); each returns 0 or -1 with errno set.
  static int QueryCapability(Device* d, void* arg);
  static int EnumerateFormat(Device* d, void* arg);
  static int GetFormat(Device* d, void* arg);
  static int SetFormat(Device* d, unsigned long request, void* arg);
  static int RequestBuffers(Device* d, int fd, void* arg);
  static int QueueOrQueryBuffer(Device* d, int fd, unsigned long request, void* arg);
  static int StreamOnOff(Device* d, int fd, unsigned long request, void* arg);
  static int StreamParameters(Device* d, unsigned long request, void* arg);
  static int QueryControl(Device* d, void* arg);
  static int Control(Device* d, unsigned long request, void* arg);
  static int Selection(Device* d, unsigned long request, void* arg);
  bool ProduceLocked(Device* d, bool wait, int timeout_ms, std::unique_lock<std::mutex>* lock);
  Device* FindDevice(const std::string& path);

  struct Mapping {
    std::shared_ptr<void> set;  // Keeps the buffer memory alive, as mapped pages do.
    void* buffer = nullptr;     // The Device::Buffer, for its mapped count.
  };
  mutable std::mutex mutex_;
  std::map<std::string, std::unique_ptr<Device>> devices_;
  std::map<const void*, Mapping> mappings_;
  std::map<int, std::unique_ptr<File>> files_;
  int next_fd_ = 1000;
};

}  // namespace plumb
