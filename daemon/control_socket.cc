// SPDX-License-Identifier: Apache-2.0
// The control socket: a bounded, non-blocking Unix stream server and its client.
#include "daemon/control_socket.h"

#include <fcntl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>

namespace plumb::plumbd {
namespace {

using Clock = std::chrono::steady_clock;

void PutBigEndian32(uint32_t v, std::vector<uint8_t>* out) {
  for (int i = 3; i >= 0; --i) out->push_back(static_cast<uint8_t>(v >> (8 * i)));
}
uint32_t GetBigEndian32(const uint8_t* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | p[3];
}

StatusOr<sockaddr_un> SocketAddress(const std::string& path) {
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  if (path.empty() || path.size() >= sizeof(addr.sun_path)) {
    return InvalidArgument("control socket path '" + path + "' is empty or longer than " +
                           std::to_string(sizeof(addr.sun_path) - 1) + " bytes");
  }
  std::memcpy(addr.sun_path, path.c_str(), path.size() + 1);
  return addr;
}

std::string Errno(const std::string& what) { return what + ": " + std::strerror(errno); }

}  // namespace

Status ControlSocketOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(SocketAddress(path).status());
  if (max_clients < 1 || max_clients > 1024) {
    return InvalidArgument("control socket max_clients must be in [1, 1024]");
  }
  if (timeout.count() <= 0) return InvalidArgument("control socket timeout must be positive");
  return Status::Ok();
}

StatusOr<std::unique_ptr<ControlSocket>> ControlSocket::Open(const ControlSocketOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  PLUMB_ASSIGN_OR_RETURN(const sockaddr_un addr, SocketAddress(options.path));
  const std::string& path = options.path;
  struct stat st {};
  if (::lstat(path.c_str(), &st) == 0) {
    if (!S_ISSOCK(st.st_mode)) {
      return FailedPrecondition("control socket " + path +
                                ": a file that is not a socket is in the way; not replaced");
    }
    // A previous run's socket, unless a daemon still answers on it.
    const int probe = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    const bool live =
        probe >= 0 && ::connect(probe, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) == 0;
    if (probe >= 0) ::close(probe);
    if (live) {
      return FailedPrecondition("control socket " + path +
                                ": another plumbd listens on it (set security.control_socket)");
    }
    ::unlink(path.c_str());
  }
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
  if (fd < 0) return Unavailable(Errno("control socket " + path + ": socket"));
  if (::bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    const Status s = Unavailable(Errno("control socket " + path + ": bind"));
    ::close(fd);
    return s;
  }
  // Owner and group only, set before listen(): nobody can connect before it holds.
  if (::chmod(path.c_str(), 0660) != 0 || ::listen(fd, 16) != 0) {
    const Status s = Unavailable(Errno("control socket " + path + ": chmod/listen"));
    ::close(fd);
    ::unlink(path.c_str());
    return s;
  }
  return std::unique_ptr<ControlSocket>(new ControlSocket(options, fd));
}

ControlSocket::~ControlSocket() {
  while (!connections_.empty()) Close(connections_.begin()->first);
  if (listen_fd_ >= 0) {
    ::close(listen_fd_);
    ::unlink(options_.path.c_str());
  }
}

void ControlSocket::AppendPollFds(std::vector<pollfd>* fds) const {
  fds->push_back({listen_fd_, POLLIN, 0});
  for (const auto& [fd, c] : connections_) {
    fds->push_back({fd, static_cast<short>(c.answered ? POLLOUT : POLLIN), 0});
  }
}

void ControlSocket::Service(const std::vector<pollfd>& fds, const Handler& handle) {
  for (const pollfd& p : fds) {
    if (p.revents == 0) continue;
    if (p.fd == listen_fd_) {
      Accept();
      continue;
    }
    auto it = connections_.find(p.fd);
    if (it == connections_.end()) continue;
    bool keep = true;
    if (p.revents & (POLLERR | POLLNVAL)) {
      keep = false;
    } else if (!it->second.answered && (p.revents & (POLLIN | POLLHUP))) {
      keep = Read(p.fd, &it->second, handle);
    }
    if (keep && it->second.answered) keep = Write(p.fd, &it->second);
    if (!keep) Close(p.fd);
  }
  const auto now = Clock::now();
  for (auto it = connections_.begin(); it != connections_.end();) {
    const int fd = it->first;
    const bool expired = now >= it->second.deadline;
    ++it;
    if (expired) {
      ++dropped_;
      Close(fd);
    }
  }
}

void ControlSocket::Accept() {
  for (int i = 0; i < 16; ++i) {
    const int fd = ::accept4(listen_fd_, nullptr, nullptr, SOCK_NONBLOCK | SOCK_CLOEXEC);
    if (fd < 0) return;  // EAGAIN: none left (or a transient error; poll tells again).
    if (static_cast<int>(connections_.size()) >= options_.max_clients) {
      ++dropped_;
      static const char kBusy[] = "refused: too many control connections\n";
      (void)::send(fd, kBusy, sizeof(kBusy) - 1, MSG_DONTWAIT | MSG_NOSIGNAL);
      ::close(fd);
      continue;
    }
    Connection c;
    ucred cred{};
    socklen_t len = sizeof(cred);
    if (::getsockopt(fd, SOL_SOCKET, SO_PEERCRED, &cred, &len) == 0) {
      c.peer.pid = cred.pid;
      c.peer.uid = cred.uid;
      c.peer.gid = cred.gid;
    }
    c.deadline = Clock::now() + options_.timeout;
    connections_.emplace(fd, std::move(c));
  }
}

bool ControlSocket::Read(int fd, Connection* c, const Handler& handle) {
  uint8_t buffer[4096];
  for (;;) {
    const ssize_t n = ::recv(fd, buffer, sizeof(buffer), MSG_DONTWAIT);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK;
    if (n == 0) {  // The client closed before a whole request.
      ++dropped_;
      return false;
    }
    c->in.insert(c->in.end(), buffer, buffer + n);
    if (c->in.size() < 4) continue;
    const uint32_t size = GetBigEndian32(c->in.data());
    if (size == 0 || size > kMaxControlRequest) {
      ++dropped_;
      Answer(c, ControlReply{"refused: a request of " + std::to_string(size) + " bytes (1.." +
                                 std::to_string(kMaxControlRequest) +
                                 " expected: a length-prefixed encoded command_t)",
                             {}});
      return true;
    }
    if (c->in.size() > 4 + size) {
      ++dropped_;
      Answer(c, ControlReply{"refused: bytes after the request", {}});
      return true;
    }
    if (c->in.size() == 4 + size) {
      ++requests_;
      const std::vector<uint8_t> request(c->in.begin() + 4, c->in.end());
      Answer(c, handle(request, c->peer));
      return true;
    }
  }
}

void ControlSocket::Answer(Connection* c, ControlReply reply) {
  c->answered = true;
  c->in.clear();
  std::string line = reply.line.substr(0, 4000);
  for (char& ch : line) {
    if (ch == '\n') ch = ' ';
  }
  c->out.assign(line.begin(), line.end());
  c->out.push_back('\n');
  PutBigEndian32(static_cast<uint32_t>(reply.payload.size()), &c->out);
  c->out.insert(c->out.end(), reply.payload.begin(), reply.payload.end());
}

bool ControlSocket::Write(int fd, Connection* c) {
  while (c->sent < c->out.size()) {
    const ssize_t n =
        ::send(fd, c->out.data() + c->sent, c->out.size() - c->sent, MSG_DONTWAIT | MSG_NOSIGNAL);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno == EAGAIN || errno == EWOULDBLOCK;  // Wait for POLLOUT.
    c->sent += static_cast<size_t>(n);
  }
  return false;  // All sent: close.
}

void ControlSocket::Close(int fd) {
  connections_.erase(fd);
  ::close(fd);
}

namespace {

// Waits for `events` on `fd` until `deadline`.
Status WaitFor(int fd, short events, Clock::time_point deadline, const std::string& path) {
  for (;;) {
    const auto left =
        std::chrono::duration_cast<std::chrono::milliseconds>(deadline - Clock::now()).count();
    if (left <= 0) return DeadlineExceeded("control socket " + path + ": no answer in time");
    pollfd p{fd, events, 0};
    const int n = ::poll(&p, 1, static_cast<int>(left));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return Unavailable(Errno("control socket " + path + ": poll"));
    if (n > 0) return Status::Ok();
  }
}

}  // namespace

StatusOr<ControlReply> SendControlRequest(const std::string& path,
                                          const std::vector<uint8_t>& request,
                                          std::chrono::milliseconds timeout) {
  PLUMB_ASSIGN_OR_RETURN(const sockaddr_un addr, SocketAddress(path));
  const auto deadline = Clock::now() + timeout;
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC | SOCK_NONBLOCK, 0);
  if (fd < 0) return Unavailable(Errno("socket"));
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0 &&
      errno != EINPROGRESS && errno != EAGAIN) {
    return Unavailable(Errno("control socket " + path));
  }
  std::vector<uint8_t> out;
  PutBigEndian32(static_cast<uint32_t>(request.size()), &out);
  out.insert(out.end(), request.begin(), request.end());
  for (size_t sent = 0; sent < out.size();) {
    PLUMB_RETURN_IF_ERROR(WaitFor(fd, POLLOUT, deadline, path));
    const ssize_t n = ::send(fd, out.data() + sent, out.size() - sent, MSG_NOSIGNAL);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (n < 0) return Unavailable(Errno("control socket " + path + ": send"));
    sent += static_cast<size_t>(n);
  }
  std::vector<uint8_t> in;
  for (;;) {
    PLUMB_RETURN_IF_ERROR(WaitFor(fd, POLLIN, deadline, path));
    uint8_t buffer[4096];
    const ssize_t n = ::recv(fd, buffer, sizeof(buffer), 0);
    if (n < 0 && (errno == EINTR || errno == EAGAIN)) continue;
    if (n < 0) return Unavailable(Errno("control socket " + path + ": recv"));
    if (n == 0) break;
    in.insert(in.end(), buffer, buffer + n);
    if (in.size() > (size_t{4} << 20)) {
      return InvalidArgument("control socket " + path + ": reply longer than 4 MB");
    }
  }
  ControlReply reply;
  const auto nl = std::find(in.begin(), in.end(), uint8_t{'\n'});
  if (nl == in.end()) {
    return InvalidArgument("control socket " + path + ": the reply has no line (" +
                           std::to_string(in.size()) + " bytes)");
  }
  reply.line.assign(in.begin(), nl);
  const size_t rest = static_cast<size_t>(in.end() - nl) - 1;
  if (rest >= 4) {
    const uint32_t size = GetBigEndian32(&*(nl + 1));
    if (size != rest - 4) {
      return InvalidArgument("control socket " + path + ": the reply's status is truncated");
    }
    reply.payload.assign(nl + 5, in.end());
  }
  return reply;
}

}  // namespace plumb::plumbd
