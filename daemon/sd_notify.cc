// SPDX-License-Identifier: Apache-2.0
// sd_notify through libsystemd, or the same datagram protocol spoken directly.
#include "daemon/sd_notify.h"

#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>

#include "solver/io/text_file.h"

#ifdef PLUMB_WITH_SYSTEMD
#include <systemd/sd-daemon.h>
#endif

namespace plumb::plumbd {

Status SendNotifyDatagram(const std::string& socket_path, const std::string& state) {
  if (socket_path.size() < 2 || (socket_path[0] != '/' && socket_path[0] != '@')) {
    return InvalidArgument("NOTIFY_SOCKET '" + socket_path +
                           "' is neither an absolute path nor an abstract socket '@name'");
  }
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (socket_path.size() >= sizeof(addr.sun_path)) {
    return InvalidArgument("NOTIFY_SOCKET '" + socket_path + "' is too long");
  }
  std::memcpy(addr.sun_path, socket_path.data(), socket_path.size());
  if (addr.sun_path[0] == '@') addr.sun_path[0] = '\0';
  const socklen_t len =
      static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + socket_path.size());
  const int fd = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (fd < 0) return IoError(std::string("notify socket: ") + std::strerror(errno));
  const ssize_t sent = ::sendto(fd, state.data(), state.size(), MSG_NOSIGNAL,
                                reinterpret_cast<const sockaddr*>(&addr), len);
  const int err = errno;
  ::close(fd);
  if (sent < 0) {
    return IoError("sending to NOTIFY_SOCKET " + socket_path + ": " + std::strerror(err));
  }
  if (static_cast<size_t>(sent) != state.size()) {
    return IoError("NOTIFY_SOCKET " + socket_path + ": datagram truncated");
  }
  return Status::Ok();
}

SystemdNotifier SystemdNotifier::FromEnvironment() {
  SystemdNotifier n;
  if (const char* s = std::getenv("NOTIFY_SOCKET"); s != nullptr) n.socket_ = s;
  const char* usec = std::getenv("WATCHDOG_USEC");
  const char* pid = std::getenv("WATCHDOG_PID");
  bool ours = true;
  if (pid != nullptr && *pid != '\0') {
    int64_t p = 0;
    ours = io::ParseInt64(pid, &p) && p == static_cast<int64_t>(::getpid());
  }
  int64_t u = 0;
  if (usec != nullptr && ours && io::ParseInt64(usec, &u) && u > 0) {
    n.watchdog_ = std::chrono::microseconds(u);
  }
  return n;
}

bool SystemdNotifier::uses_libsystemd() const {
#ifdef PLUMB_WITH_SYSTEMD
  return true;
#else
  return false;
#endif
}

Status SystemdNotifier::Notify(const std::string& state) {
  if (!enabled()) return Status::Ok();
#ifdef PLUMB_WITH_SYSTEMD
  // unset_environment = 0: children (none) and later calls keep seeing NOTIFY_SOCKET.
  const int r = sd_notify(0, state.c_str());
  if (r < 0) return IoError("sd_notify to " + socket_ + ": " + std::strerror(-r));
  return Status::Ok();
#else
  return SendNotifyDatagram(socket_, state);
#endif
}

Status SystemdNotifier::Ready(const std::string& status_line) {
  return Notify("READY=1\nSTATUS=" + status_line);
}
Status SystemdNotifier::SetStatus(const std::string& status_line) {
  return Notify("STATUS=" + status_line);
}
Status SystemdNotifier::Watchdog() { return Notify("WATCHDOG=1"); }
Status SystemdNotifier::Reloading() { return Notify("RELOADING=1"); }
Status SystemdNotifier::Stopping() { return Notify("STOPPING=1"); }

}  // namespace plumb::plumbd
