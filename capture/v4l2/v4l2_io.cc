// SPDX-License-Identifier: Apache-2.0
// The system implementation of the V4L2 seam: libv4l2 or the raw system calls.
#include "capture/v4l2/v4l2_io.h"

#include <dirent.h>
#include <fcntl.h>
#include <libv4l2.h>
#include <sys/ioctl.h>
#include <sys/mman.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>

namespace plumb {
namespace {

class SystemIo : public V4l2Io {
 public:
  explicit SystemIo(bool use_libv4l) : libv4l_(use_libv4l) {}

  std::vector<std::string> ListDevices() override {
    std::vector<std::string> nodes;
    DIR* dir = opendir("/dev");
    if (dir == nullptr) return nodes;
    while (dirent* e = readdir(dir)) {
      const std::string name = e->d_name;
      if (name.rfind("video", 0) == 0 && name.size() > 5 &&
          std::all_of(name.begin() + 5, name.end(), [](char c) { return c >= '0' && c <= '9'; })) {
        nodes.push_back("/dev/" + name);
      }
    }
    closedir(dir);
    std::sort(nodes.begin(), nodes.end(), [](const std::string& a, const std::string& b) {
      return a.size() != b.size() ? a.size() < b.size() : a < b;
    });
    return nodes;
  }
  int Open(const std::string& path, int flags) override {
    return libv4l_ ? v4l2_open(path.c_str(), flags) : ::open(path.c_str(), flags);
  }
  int Close(int fd) override { return libv4l_ ? v4l2_close(fd) : ::close(fd); }
  int Ioctl(int fd, unsigned long request, void* arg) override {
    int r;
    do {
      r = libv4l_ ? v4l2_ioctl(fd, request, arg) : ::ioctl(fd, request, arg);
    } while (r == -1 && errno == EINTR);
    return r;
  }
  void* Mmap(size_t length, int prot, int flags, int fd, off_t offset) override {
    return libv4l_ ? v4l2_mmap(nullptr, length, prot, flags, fd, offset)
                   : ::mmap(nullptr, length, prot, flags, fd, offset);
  }
  int Munmap(void* address, size_t length) override {
    return libv4l_ ? v4l2_munmap(address, length) : ::munmap(address, length);
  }
  int Poll(pollfd* fds, nfds_t count, int timeout_ms) override {
    return ::poll(fds, count, timeout_ms);
  }

 private:
  bool libv4l_;
};

}  // namespace

std::shared_ptr<V4l2Io> SystemV4l2Io(bool use_libv4l) {
  return std::make_shared<SystemIo>(use_libv4l);
}

std::string FourccName(uint32_t fourcc) {
  std::string s;
  for (int i = 0; i < 4; ++i) {
    const char c = static_cast<char>((fourcc >> (8 * i)) & 0xff);
    s += (c >= 32 && c < 127) ? c : '?';
  }
  while (!s.empty() && s.back() == ' ') s.pop_back();
  return s;
}

}  // namespace plumb
