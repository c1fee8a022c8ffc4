// SPDX-License-Identifier: Apache-2.0
// Tests of the sd_notify protocol against a datagram socket the test owns (path and abstract
// names), the watchdog environment, and the notifier used by plumbd.
#include "daemon/sd_notify.h"

#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstdlib>
#include <cstring>

namespace plumb::plumbd {
namespace {

// A notify socket like systemd's: AF_UNIX datagrams.
class NotifySocket {
 public:
  explicit NotifySocket(const std::string& name) : name_(name) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::memcpy(addr.sun_path, name.data(), name.size());
    if (name[0] == '@') addr.sun_path[0] = '\0';
    if (name[0] == '/') ::unlink(name.c_str());
    const socklen_t len = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + name.size());
    bound_ = ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), len) == 0;
  }
  ~NotifySocket() {
    ::close(fd_);
    if (name_[0] == '/') ::unlink(name_.c_str());
  }
  bool bound() const { return bound_; }
  std::string Receive(int timeout_ms = 2000) {
    pollfd p{fd_, POLLIN, 0};
    if (::poll(&p, 1, timeout_ms) <= 0) return "<timeout>";
    char buf[4096];
    const ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
    return n < 0 ? "<error>" : std::string(buf, static_cast<size_t>(n));
  }

 private:
  std::string name_;
  int fd_ = -1;
  bool bound_ = false;
};

TEST(SdNotifyTest, DatagramToAPathSocket) {
  const std::string path = ::testing::TempDir() + "/notify-" + std::to_string(::getpid());
  NotifySocket sock(path);
  ASSERT_TRUE(sock.bound());
  ASSERT_TRUE(SendNotifyDatagram(path, "READY=1\nSTATUS=hello").ok());
  EXPECT_EQ(sock.Receive(), "READY=1\nSTATUS=hello");
}

TEST(SdNotifyTest, DatagramToAnAbstractSocket) {
  const std::string name = "@plumb-notify-test-" + std::to_string(::getpid());
  NotifySocket sock(name);
  ASSERT_TRUE(sock.bound());
  ASSERT_TRUE(SendNotifyDatagram(name, "WATCHDOG=1").ok());
  EXPECT_EQ(sock.Receive(), "WATCHDOG=1");
}

TEST(SdNotifyTest, BadSocketsAreErrorsNotCrashes) {
  EXPECT_EQ(SendNotifyDatagram("relative/path", "READY=1").code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(SendNotifyDatagram("/nonexistent/notify", "READY=1").code(), StatusCode::kIoError);
  EXPECT_FALSE(SendNotifyDatagram("/" + std::string(200, 'x'), "READY=1").ok());
}

TEST(SdNotifyTest, NotifierFromEnvironment) {
  const std::string path = ::testing::TempDir() + "/notify-env-" + std::to_string(::getpid());
  NotifySocket sock(path);
  ASSERT_TRUE(sock.bound());
  ::setenv("NOTIFY_SOCKET", path.c_str(), 1);
  ::setenv("WATCHDOG_USEC", "3000000", 1);
  ::setenv("WATCHDOG_PID", std::to_string(::getpid()).c_str(), 1);
  SystemdNotifier n = SystemdNotifier::FromEnvironment();
  EXPECT_TRUE(n.enabled());
  EXPECT_EQ(n.watchdog_timeout(), std::chrono::seconds(3));
  ASSERT_TRUE(n.Ready("collecting").ok());
  EXPECT_EQ(sock.Receive(), "READY=1\nSTATUS=collecting");
  ASSERT_TRUE(n.Watchdog().ok());
  EXPECT_EQ(sock.Receive(), "WATCHDOG=1");
  ASSERT_TRUE(n.Stopping().ok());
  EXPECT_EQ(sock.Receive(), "STOPPING=1");

  // A watchdog meant for another process is not ours.
  ::setenv("WATCHDOG_PID", "1", 1);
  EXPECT_EQ(SystemdNotifier::FromEnvironment().watchdog_timeout().count(), 0);
  ::unsetenv("NOTIFY_SOCKET");
  ::unsetenv("WATCHDOG_USEC");
  ::unsetenv("WATCHDOG_PID");
  SystemdNotifier off = SystemdNotifier::FromEnvironment();
  EXPECT_FALSE(off.enabled());
  EXPECT_TRUE(off.Ready("x").ok());  // Nothing to send to: not an error.
}

}  // namespace
}  // namespace plumb::plumbd
