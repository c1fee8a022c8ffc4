// SPDX-License-Identifier: Apache-2.0
// Atomic files and the layout of plumbd's state directory.
#include "daemon/state_directory.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <vector>

#include "solver/io/text_file.h"

namespace plumb::plumbd {
namespace fs = std::filesystem;
namespace {

std::string Errno(const std::string& what) { return what + ": " + std::strerror(errno); }

Status FsyncPath(const std::string& path, bool directory) {
  const int fd = ::open(path.c_str(), (directory ? O_RDONLY | O_DIRECTORY : O_RDONLY) | O_CLOEXEC);
  if (fd < 0) return IoError(Errno("opening " + path + " for fsync"));
  const int r = ::fsync(fd);
  const int err = errno;
  ::close(fd);
  if (r != 0) {
    errno = err;
    return IoError(Errno("fsync of " + path));
  }
  return Status::Ok();
}

std::string Parent(const std::string& path) {
  const fs::path p = fs::path(path).parent_path();
  return p.empty() ? "." : p.string();
}

// What a crash can leave behind: temporaries of atomic replaces (`*.tmp-<pid>`, `*.tmp`,
// `.current-<pid>`),
// a calibration folder being staged (`history/.staging-*`) or removed (`history/.removing-*`).
// None of them is ever read; they are removed at the next Open().
void RemoveLeftovers(const std::string& path) {
  std::error_code ec;
  for (const std::string& dir : {path, path + "/history"}) {
    for (const auto& entry : fs::directory_iterator(dir, ec)) {
      const std::string n = entry.path().filename().string();
      const bool leftover = n == ".space-probe" || n.rfind(".staging-", 0) == 0 ||
                            n.rfind(".removing-", 0) == 0 || n.rfind(".current-", 0) == 0 ||
                            n.find(".tmp-") != std::string::npos ||
                            (n.size() > 4 && n.compare(n.size() - 4, 4, ".tmp") == 0);
      std::error_code remove_ec;
      if (leftover) fs::remove_all(entry.path(), remove_ec);
    }
  }
}

std::string UtcStamp() {
  const auto now = std::chrono::system_clock::now();
  const std::time_t t = std::chrono::system_clock::to_time_t(now);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof(buf), "%Y%m%dT%H%M%SZ", &tm);
  const auto ms =
      std::chrono::duration_cast<std::chrono::milliseconds>(now.time_since_epoch()).count() % 1000;
  char out[48];
  std::snprintf(out, sizeof(out), "%s%03lld", buf, static_cast<long long>(ms));
  return out;
}

}  // namespace

Status WriteFileAtomically(const std::string& path, const std::string& contents) {
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
  if (fd < 0) return IoError(Errno("creating " + tmp));
  size_t done = 0;
  while (done < contents.size()) {
    const ssize_t n = ::write(fd, contents.data() + done, contents.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      if (n == 0) errno = ENOSPC;
      Status s = IoError(Errno("writing " + tmp));
      ::close(fd);
      ::unlink(tmp.c_str());
      return s;
    }
    done += static_cast<size_t>(n);
  }
  if (::fsync(fd) != 0) {
    Status s = IoError(Errno("fsync of " + tmp));
    ::close(fd);
    ::unlink(tmp.c_str());
    return s;
  }
  ::close(fd);
  if (::rename(tmp.c_str(), path.c_str()) != 0) {
    Status s = IoError(Errno("renaming " + tmp + " to " + path));
    ::unlink(tmp.c_str());
    return s;
  }
  return FsyncPath(Parent(path), true);
}

StatusOr<StateDirectory> StateDirectory::Open(const std::string& path) {
  std::error_code ec;
  fs::create_directories(path + "/history", ec);
  if (ec) return IoError("state directory " + path + ": " + ec.message());
  const std::string probe = path + "/.writable";
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
  if (fd < 0) return IoError(Errno("state directory " + path + " is not writable"));
  ::close(fd);
  ::unlink(probe.c_str());
  RemoveLeftovers(path);
  return StateDirectory(path);
}

StatusOr<Session> StateDirectory::LoadSession() const {
  const std::string file = path_ + "/session.json";
  std::ifstream in(file);
  if (!in) return Session{};
  Session s;
  try {
    const nlohmann::json j = nlohmann::json::parse(in);
    s.collecting = j.at("collecting").get<bool>();
    s.hanging = j.at("hanging").get<int>();
    s.last_calibration_id = j.at("last_calibration_id").get<int64_t>();
    s.collection_started_unix_ns = j.value("collection_started_unix_ns", int64_t{0});
    if (j.contains("image_sizes")) {
      for (const auto& [id, size] : j.at("image_sizes").items()) {
        const int w = size.at(0).get<int>(), h = size.at(1).get<int>();
        if (w <= 0 || h <= 0) {
          return InvalidArgument(file + ": image_sizes." + id + " must be two positive integers");
        }
        s.image_sizes[id] = {w, h};
      }
    }
  } catch (const std::exception& e) {
    return InvalidArgument(file + ": corrupt session file (" + e.what() + ")");
  }
  if (s.hanging < 0) return InvalidArgument(file + ": hanging must be >= 0");
  return s;
}

Status StateDirectory::SaveSession(const Session& s) const {
  nlohmann::json j;
  j["collecting"] = s.collecting;
  j["hanging"] = s.hanging;
  j["last_calibration_id"] = s.last_calibration_id;
  j["collection_started_unix_ns"] = s.collection_started_unix_ns;
  j["image_sizes"] = nlohmann::json::object();
  for (const auto& [id, size] : s.image_sizes) j["image_sizes"][id] = {size.first, size.second};
  return WriteFileAtomically(path_ + "/session.json", j.dump(2) + "\n");
}

Status StateDirectory::ProbeSpace(int64_t bytes) const {
  const std::string probe = path_ + "/.space-probe";
  const int fd = ::open(probe.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0640);
  if (fd < 0) return IoError(Errno("probing " + path_));
  const std::vector<char> zeros(static_cast<size_t>(std::max<int64_t>(bytes, 0)), 0);
  size_t done = 0;
  int err = 0;
  while (done < zeros.size()) {
    const ssize_t n = ::write(fd, zeros.data() + done, zeros.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      err = n < 0 ? errno : ENOSPC;
      break;
    }
    done += static_cast<size_t>(n);
  }
  ::close(fd);
  ::unlink(probe.c_str());
  if (err != 0) {
    errno = err;
    return IoError(Errno("writing " + std::to_string(bytes) + " bytes in " + path_));
  }
  return Status::Ok();
}

Status StateDirectory::ArchiveObservationLog() const {
  const std::string log = ObservationLogPath();
  if (::access(log.c_str(), F_OK) != 0) return Status::Ok();
  // Never over an older archive (two resets within a millisecond, or a clock stepped back).
  const std::string stem = HistoryPath() + "/observations-" + UtcStamp();
  std::string dest = stem + ".lcmlog";
  for (int n = 1; ::access(dest.c_str(), F_OK) == 0; ++n) {
    dest = stem + "-" + std::to_string(n) + ".lcmlog";
  }
  if (::rename(log.c_str(), dest.c_str()) != 0) {
    return IoError(Errno("archiving " + log + " to " + dest));
  }
  PLUMB_RETURN_IF_ERROR(FsyncPath(HistoryPath(), true));
  return FsyncPath(path_, true);
}

StatusOr<std::string> StateDirectory::PublishCalibration(
    int64_t id, const std::function<Status(const std::string& folder)>& write_files,
    int keep) const {
  const std::string name = std::to_string(id) + "-" + UtcStamp();
  const std::string staging = HistoryPath() + "/.staging-" + name;
  const std::string final_dir = HistoryPath() + "/" + name;
  std::error_code ec;
  fs::remove_all(staging, ec);
  fs::create_directories(staging, ec);
  if (ec) return IoError("creating " + staging + ": " + ec.message());
  Status s = write_files(staging);
  if (s.ok()) {
    // Every file of the folder reaches the disk before the folder is renamed into place.
    for (const auto& entry : fs::recursive_directory_iterator(staging, ec)) {
      if (!s.ok()) break;
      s = FsyncPath(entry.path().string(), entry.is_directory());
    }
    if (s.ok()) s = FsyncPath(staging, true);
  }
  if (s.ok() && ::rename(staging.c_str(), final_dir.c_str()) != 0) {
    s = IoError(Errno("renaming " + staging + " to " + final_dir));
  }
  if (!s.ok()) {
    fs::remove_all(staging, ec);
    return s;
  }
  PLUMB_RETURN_IF_ERROR(FsyncPath(HistoryPath(), true));

  // current -> history/<name>, swapped with one rename.
  const std::string link_tmp = path_ + "/.current-" + std::to_string(::getpid());
  ::unlink(link_tmp.c_str());
  if (::symlink(("history/" + name).c_str(), link_tmp.c_str()) != 0) {
    return IoError(Errno("creating the symlink " + link_tmp));
  }
  if (::rename(link_tmp.c_str(), (path_ + "/current").c_str()) != 0) {
    const Status err = IoError(Errno("replacing " + path_ + "/current"));
    ::unlink(link_tmp.c_str());
    return err;
  }
  // calibration.json at the top, for readers that do not follow the symlink.
  std::ifstream in(final_dir + "/calibration.json", std::ios::binary);
  if (in) {
    std::ostringstream text;
    text << in.rdbuf();
    PLUMB_RETURN_IF_ERROR(WriteFileAtomically(CalibrationJsonPath(), text.str()));
  } else {
    PLUMB_RETURN_IF_ERROR(FsyncPath(path_, true));
  }

  // Keep the newest `keep` calibration folders (names start with the increasing id).
  std::vector<std::pair<int64_t, fs::path>> folders;
  for (const auto& entry : fs::directory_iterator(HistoryPath(), ec)) {
    const std::string n = entry.path().filename().string();
    if (!entry.is_directory() || n.empty() || n[0] == '.') continue;
    const size_t dash = n.find('-');
    int64_t folder_id = 0;
    if (dash == std::string::npos ||
        !io::ParseInt64(std::string_view(n).substr(0, dash), &folder_id)) {
      continue;
    }
    folders.emplace_back(folder_id, entry.path());
  }
  std::sort(folders.begin(), folders.end());
  const int excess = static_cast<int>(folders.size()) - std::max(keep, 1);
  for (int i = 0; i < excess; ++i) {
    // Renamed out of the history first, so that a crash in the middle of removing its files
    // never leaves a half calibration folder behind (Open() removes what is left).
    const fs::path& folder = folders[static_cast<size_t>(i)].second;
    const fs::path doomed = folder.parent_path() / (".removing-" + folder.filename().string());
    fs::rename(folder, doomed, ec);
    fs::remove_all(ec ? folder : doomed, ec);
  }
  return final_dir;
}

}  // namespace plumb::plumbd
