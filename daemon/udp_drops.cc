// SPDX-License-Identifier: Apache-2.0
// Kernel receive drops of this process's UDP sockets, from /proc.
#include "daemon/udp_drops.h"

#include <filesystem>
#include <fstream>
#include <sstream>
#include <unordered_set>
#include <vector>

namespace plumb::plumbd {
namespace {

// The inodes of the sockets among the descriptors of `fd_dir` ("socket:[123]" links).
std::unordered_set<uint64_t> SocketInodes(const std::string& fd_dir) {
  std::unordered_set<uint64_t> inodes;
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(fd_dir, ec)) {
    std::error_code link_ec;
    const std::string target = std::filesystem::read_symlink(entry.path(), link_ec).string();
    if (link_ec || target.rfind("socket:[", 0) != 0 || target.back() != ']') continue;
    try {
      inodes.insert(std::stoull(target.substr(8, target.size() - 9)));
    } catch (const std::exception&) {
    }
  }
  return inodes;
}

// Adds the drops of the rows of one table whose inode is in `inodes`; false if unreadable.
// Columns: sl local rem st tx:rx tr:when retrnsmt uid timeout inode ref pointer drops.
bool AddDrops(const std::string& path, const std::unordered_set<uint64_t>& inodes, int64_t* drops) {
  std::ifstream in(path);
  if (!in) return false;
  std::string line;
  std::getline(in, line);  // The header.
  while (std::getline(in, line)) {
    std::istringstream row(line);
    std::vector<std::string> f;
    for (std::string field; row >> field;) f.push_back(field);
    if (f.size() < 13) continue;
    try {
      if (inodes.count(std::stoull(f[9])) != 0) *drops += std::stoll(f[12]);
    } catch (const std::exception&) {
    }
  }
  return true;
}

}  // namespace

int64_t OwnUdpReceiveDrops(const std::string& net_dir, const std::string& fd_dir) {
  const std::unordered_set<uint64_t> inodes = SocketInodes(fd_dir);
  int64_t drops = 0;
  const bool v4 = AddDrops(net_dir + "/udp", inodes, &drops);
  const bool v6 = AddDrops(net_dir + "/udp6", inodes, &drops);
  return v4 || v6 ? drops : -1;
}

}  // namespace plumb::plumbd
