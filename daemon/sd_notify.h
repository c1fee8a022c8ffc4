// SPDX-License-Identifier: Apache-2.0
// The systemd service notification protocol (sd_notify): READY=1, STATUS=, WATCHDOG=1,
// RELOADING=1, STOPPING=1 sent as datagrams to $NOTIFY_SOCKET, and the watchdog interval from
// $WATCHDOG_USEC. Through libsystemd's sd_notify when built with PLUMB_WITH_SYSTEMD, else by
// speaking the protocol directly (one AF_UNIX datagram per message).
#pragma once

#include <chrono>
#include <string>

#include "solver/status.h"

namespace plumb::plumbd {

// Sends one notification datagram (newline-separated "KEY=value" assignments) to the AF_UNIX
// datagram socket at `socket_path`; a leading '@' names an abstract socket. This is the wire
// protocol of sd_notify(3), always compiled so that it can be tested without libsystemd.
Status SendNotifyDatagram(const std::string& socket_path, const std::string& state);

// What the service manager asked for, read once from the environment. Not thread-safe; the
// daemon's main loop owns it.
class SystemdNotifier {
 public:
  // NOTIFY_SOCKET, WATCHDOG_USEC and WATCHDOG_PID (the watchdog is only ours when WATCHDOG_PID is
  // unset or our pid).
  static SystemdNotifier FromEnvironment();

  // True when a service manager listens ($NOTIFY_SOCKET is set).
  bool enabled() const { return !socket_.empty(); }
  // The watchdog timeout; zero when no watchdog is configured. Ping at least twice per period.
  std::chrono::microseconds watchdog_timeout() const { return watchdog_; }
  bool uses_libsystemd() const;

  // Sends `state` ("READY=1\nSTATUS=collecting"). Ok (and nothing sent) when not enabled.
  Status Notify(const std::string& state);
  Status Ready(const std::string& status_line);
  Status SetStatus(const std::string& status_line);
  Status Watchdog();
  Status Reloading();
  Status Stopping();

 private:
  std::string socket_;
  std::chrono::microseconds watchdog_{0};
};

}  // namespace plumb::plumbd
