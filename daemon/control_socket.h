// SPDX-License-Identifier: Apache-2.0
// The control socket of plumbd: a Unix stream socket (mode 0660, the file permissions being the
// access control) on which `plumb ctl` sends one length-prefixed encoded command_t and reads the
// reply. Non-blocking and bounded: a client that sends garbage, a huge length or nothing at all
// is answered or dropped without ever blocking the main loop.
//
// The protocol, per connection: the client sends a 4-byte big-endian length N (1..kMaxRequest)
// and N bytes (an encoded command_t); the server answers with one text line ("ok: ..." or
// "refused: ...", '\n'-terminated), then a 4-byte big-endian length M and M bytes (the encoded
// status_v3_t after the command; M = 0 when there is none), and closes the connection.
#pragma once

#include <poll.h>
#include <sys/types.h>

#include <chrono>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "solver/status.h"

namespace plumb::plumbd {

constexpr uint32_t kMaxControlRequest = 16384;

struct ControlSocketOptions {
  std::string path;
  int max_clients = 8;                      // Connections served at once; more are closed at once.
  std::chrono::milliseconds timeout{2000};  // A connection's whole life.
  Status Check() const;
};

// Who sent a request (SO_PEERCRED of the connection).
struct ControlPeer {
  pid_t pid = -1;
  uid_t uid = static_cast<uid_t>(-1);
  gid_t gid = static_cast<gid_t>(-1);
};

struct ControlReply {
  std::string line;              // Without the newline.
  std::vector<uint8_t> payload;  // The encoded status.
};

class ControlSocket {
 public:
  // Binds `options.path` (replacing a stale socket there, refusing any other file), sets mode
  // 0660 before listening, listens.
  static StatusOr<std::unique_ptr<ControlSocket>> Open(const ControlSocketOptions& options);
  ~ControlSocket();  // Closes every connection, removes the socket file.
  ControlSocket(const ControlSocket&) = delete;
  ControlSocket& operator=(const ControlSocket&) = delete;

  // The descriptors to poll (the listening socket and each connection, with their events).
  void AppendPollFds(std::vector<pollfd>* fds) const;
  // Handles what `fds` (as returned by poll, any order, others ignored) say, and expires the
  // connections past their timeout. `handle` answers a complete request; a request refused here
  // (size) is answered with "refused: ..." without calling it.
  using Handler =
      std::function<ControlReply(const std::vector<uint8_t>& request, const ControlPeer& peer)>;
  void Service(const std::vector<pollfd>& fds, const Handler& handle);

  const std::string& path() const { return options_.path; }
  int64_t requests() const { return requests_; }
  int64_t dropped() const { return dropped_; }  // Timed out, too many, or bad framing.

 private:
  struct Connection {
    ControlPeer peer;
    std::chrono::steady_clock::time_point deadline;
    std::vector<uint8_t> in;
    std::vector<uint8_t> out;
    size_t sent = 0;
    bool answered = false;
  };
  explicit ControlSocket(ControlSocketOptions options, int fd)
      : options_(std::move(options)), listen_fd_(fd) {}
  void Accept();
  // Reads what is there; returns false when the connection is to be closed.
  bool Read(int fd, Connection* c, const Handler& handle);
  bool Write(int fd, Connection* c);
  void Answer(Connection* c, ControlReply reply);
  void Close(int fd);

  ControlSocketOptions options_;
  int listen_fd_ = -1;
  std::map<int, Connection> connections_;
  int64_t requests_ = 0;
  int64_t dropped_ = 0;
};

}  // namespace plumb::plumbd

namespace plumb::plumbd {

// The client side (plumb ctl): connects to `path`, sends `request`, reads the reply; every step
// within `timeout`. kUnavailable when nothing listens there, with the path and the reason.
StatusOr<ControlReply> SendControlRequest(const std::string& path,
                                          const std::vector<uint8_t>& request,
                                          std::chrono::milliseconds timeout);

}  // namespace plumb::plumbd
