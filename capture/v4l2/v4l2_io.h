// SPDX-License-Identifier: Apache-2.0
// The seam between the V4L2 backend and the kernel: the handful of system calls a V4L2 capture
// client makes (open, ioctl, mmap, poll, close), behind an interface. The system implementation
// goes through libv4l2 (which passes native formats straight to the driver); tests substitute a
// fake device (fake_v4l2_device.h) that follows the kernel's semantics. Calls return what the
// system calls return (-1 / MAP_FAILED) and report the cause in errno.
#pragma once

#include <poll.h>
#include <sys/types.h>

#include <memory>
#include <string>
#include <vector>

namespace plumb {

class V4l2Io {
 public:
  virtual ~V4l2Io() = default;

  // Video device nodes present (/dev/video*), sorted.
  virtual std::vector<std::string> ListDevices() = 0;
  virtual int Open(const std::string& path, int flags) = 0;
  virtual int Close(int fd) = 0;
  virtual int Ioctl(int fd, unsigned long request, void* arg) = 0;
  virtual void* Mmap(size_t length, int prot, int flags, int fd, off_t offset) = 0;
  virtual int Munmap(void* address, size_t length) = 0;
  virtual int Poll(pollfd* fds, nfds_t count, int timeout_ms) = 0;
};

// The kernel, through libv4l2 (`use_libv4l`, the default) or the raw system calls. Thread-safe.
std::shared_ptr<V4l2Io> SystemV4l2Io(bool use_libv4l = true);

// "GREY", "YUYV", "MJPG", ... for a V4L2 fourcc.
std::string FourccName(uint32_t fourcc);

}  // namespace plumb
