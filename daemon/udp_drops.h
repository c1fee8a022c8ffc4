// SPDX-License-Identifier: Apache-2.0
// The datagrams the kernel dropped on this process's own UDP sockets (its receive buffer was
// full): how plumbd counts the LCM messages lost before LCM saw them (status_v4_t).
#pragma once

#include <cstdint>
#include <string>

namespace plumb::plumbd {

// The sum of the `drops` column of `net_dir`/udp and `net_dir`/udp6 over the sockets whose
// inodes are among the descriptors in `fd_dir` (defaults: this process). -1 when neither table
// can be read (no /proc). Any thread.
int64_t OwnUdpReceiveDrops(const std::string& net_dir = "/proc/self/net",
                           const std::string& fd_dir = "/proc/self/fd");

}  // namespace plumb::plumbd
