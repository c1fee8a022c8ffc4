// SPDX-License-Identifier: Apache-2.0
// Tests of OwnUdpReceiveDrops: datagrams sent to one of this process's sockets faster than it
// reads them are counted, exactly the ones it never received.
#include "daemon/udp_drops.h"

#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <vector>

namespace plumb::plumbd {
namespace {

TEST(UdpDropsTest, CountsTheDatagramsAFullReceiveBufferDropped) {
  const int64_t before = OwnUdpReceiveDrops();
  if (before < 0) GTEST_SKIP() << "no /proc/self/net/udp";
  const int rx = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  const int tx = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  ASSERT_GE(rx, 0);
  ASSERT_GE(tx, 0);
  int small = 4096;  // The kernel doubles it and keeps a minimum: a few datagrams fit.
  ASSERT_EQ(::setsockopt(rx, SOL_SOCKET, SO_RCVBUF, &small, sizeof(small)), 0);
  sockaddr_in addr{};
  addr.sin_family = AF_INET;
  addr.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ASSERT_EQ(::bind(rx, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)), 0);
  socklen_t len = sizeof(addr);
  ASSERT_EQ(::getsockname(rx, reinterpret_cast<sockaddr*>(&addr), &len), 0);
  const std::vector<char> payload(1000, 'x');
  constexpr int kSent = 200;
  for (int i = 0; i < kSent; ++i) {
    ASSERT_EQ(::sendto(tx, payload.data(), payload.size(), 0, reinterpret_cast<sockaddr*>(&addr),
                       sizeof(addr)),
              static_cast<ssize_t>(payload.size()));
  }
  int received = 0;
  std::vector<char> buffer(2000);
  while (::recv(rx, buffer.data(), buffer.size(), MSG_DONTWAIT) > 0) ++received;
  EXPECT_GT(received, 0);
  EXPECT_LT(received, kSent);
  // Every datagram sent over loopback either arrived or was dropped at the full buffer.
  EXPECT_EQ(OwnUdpReceiveDrops() - before, kSent - received);
  ::close(tx);
  ::close(rx);
  // A closed socket's drops are no longer this process's.
  EXPECT_EQ(OwnUdpReceiveDrops(), before);
}

}  // namespace
}  // namespace plumb::plumbd
