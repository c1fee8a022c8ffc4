// SPDX-License-Identifier: Apache-2.0
// The LCM log file format: reading (with resynchronization) and crash-safe appending.
#include "daemon/event_log.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <fstream>

namespace plumb::plumbd {
namespace {

constexpr uint32_t kSyncWord = 0xEDA1DA01u;
constexpr int kHeaderBytes = 4 + 8 + 8 + 4 + 4;
constexpr int64_t kMaxChannelBytes = 256;     // LCM's own limit is 63.
constexpr int64_t kMaxEventBytes = 64 << 20;  // Far above any plumb message.

uint64_t ReadBe(const uint8_t* p, int n) {
  uint64_t v = 0;
  for (int i = 0; i < n; ++i) v = (v << 8) | p[i];
  return v;
}
void WriteBe(uint64_t v, int n, std::vector<uint8_t>* out) {
  for (int i = n - 1; i >= 0; --i) out->push_back(static_cast<uint8_t>(v >> (8 * i)));
}
std::string Errno(const std::string& what) { return what + ": " + std::strerror(errno); }

// Parses one event at `pos`; false when the bytes there are not a whole event.
bool ParseEvent(const std::vector<uint8_t>& b, size_t pos, LogEvent* e, size_t* end) {
  if (b.size() - pos < static_cast<size_t>(kHeaderBytes)) return false;
  const uint8_t* p = b.data() + pos;
  if (ReadBe(p, 4) != kSyncWord) return false;
  const int64_t channel_len = static_cast<int32_t>(ReadBe(p + 20, 4));
  const int64_t data_len = static_cast<int32_t>(ReadBe(p + 24, 4));
  if (channel_len <= 0 || channel_len > kMaxChannelBytes || data_len < 0 ||
      data_len > kMaxEventBytes) {
    return false;
  }
  const size_t total = kHeaderBytes + static_cast<size_t>(channel_len + data_len);
  if (b.size() - pos < total) return false;
  e->event_number = static_cast<int64_t>(ReadBe(p + 4, 8));
  e->timestamp_us = static_cast<int64_t>(ReadBe(p + 12, 8));
  e->channel.assign(reinterpret_cast<const char*>(p + kHeaderBytes),
                    static_cast<size_t>(channel_len));
  e->data.assign(p + kHeaderBytes + channel_len, p + total);
  *end = pos + total;
  return true;
}

}  // namespace

StatusOr<EventLogContents> ReadEventLog(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    if (errno == ENOENT) return NotFound(path + ": no such log file");
    return IoError(Errno(path));
  }
  std::vector<uint8_t> bytes((std::istreambuf_iterator<char>(in)),
                             std::istreambuf_iterator<char>());
  if (in.bad()) return IoError(path + ": read failed");
  EventLogContents out;
  out.file_bytes = static_cast<int64_t>(bytes.size());
  size_t pos = 0;
  while (pos < bytes.size()) {
    LogEvent e;
    size_t end = 0;
    if (ParseEvent(bytes, pos, &e, &end)) {
      out.events.push_back(std::move(e));
      out.valid_bytes = static_cast<int64_t>(end);
      pos = end;
      continue;
    }
    // Resynchronize: the next sync word that starts a whole event.
    size_t next = pos + 1;
    bool found = false;
    for (; next + kHeaderBytes <= bytes.size(); ++next) {
      if (ReadBe(bytes.data() + next, 4) == kSyncWord && ParseEvent(bytes, next, &e, &end)) {
        found = true;
        break;
      }
    }
    if (!found) break;  // A torn tail: everything from valid_bytes on.
    out.skipped_bytes += static_cast<int64_t>(next - pos);
    pos = next;
  }
  return out;
}

EventLogWriter::EventLogWriter(std::string path, int fd, int64_t size, int64_t next_event,
                               EventLogWriterOptions options)
    : path_(std::move(path)),
      fd_(fd),
      size_(size),
      next_event_number_(next_event),
      options_(options) {}

EventLogWriter::~EventLogWriter() { (void)Close(); }

StatusOr<std::unique_ptr<EventLogWriter>> EventLogWriter::Open(const std::string& path,
                                                               EventLogWriterOptions options) {
  int64_t valid = 0;
  int64_t next = 0;
  StatusOr<EventLogContents> existing = ReadEventLog(path);
  if (existing.ok()) {
    valid = existing->valid_bytes;
    if (!existing->events.empty()) next = existing->events.back().event_number + 1;
  } else if (existing.status().code() != StatusCode::kNotFound) {
    return existing.status();
  }
  const int fd = ::open(path.c_str(), O_WRONLY | O_CREAT | O_CLOEXEC, 0640);
  if (fd < 0) return IoError(Errno("opening the observation log " + path));
  struct stat st {};
  if (::fstat(fd, &st) != 0) {
    const Status s = IoError(Errno(path));
    ::close(fd);
    return s;
  }
  if (st.st_size != valid) {
    // A torn last event (crash mid-write) or trailing garbage: cut it so that appending continues
    // on an event boundary.
    if (::ftruncate(fd, valid) != 0) {
      const Status s = IoError(Errno("truncating the torn tail of " + path));
      ::close(fd);
      return s;
    }
  }
  if (::lseek(fd, valid, SEEK_SET) < 0) {
    const Status s = IoError(Errno(path));
    ::close(fd);
    return s;
  }
  return std::unique_ptr<EventLogWriter>(new EventLogWriter(path, fd, valid, next, options));
}

Status EventLogWriter::Append(const std::string& channel, int64_t timestamp_us, const void* data,
                              size_t size) {
  if (fd_ < 0) return FailedPrecondition(path_ + ": the log is closed");
  if (channel.empty() || static_cast<int64_t>(channel.size()) > kMaxChannelBytes ||
      static_cast<int64_t>(size) > kMaxEventBytes) {
    return InvalidArgument(path_ + ": event channel or size out of range");
  }
  std::vector<uint8_t> event;
  event.reserve(kHeaderBytes + channel.size() + size);
  WriteBe(kSyncWord, 4, &event);
  WriteBe(static_cast<uint64_t>(next_event_number_), 8, &event);
  WriteBe(static_cast<uint64_t>(timestamp_us), 8, &event);
  WriteBe(channel.size(), 4, &event);
  WriteBe(size, 4, &event);
  event.insert(event.end(), channel.begin(), channel.end());
  const auto* d = static_cast<const uint8_t*>(data);
  event.insert(event.end(), d, d + size);

  size_t done = 0;
  while (done < event.size()) {
    const ssize_t n = ::write(fd_, event.data() + done, event.size() - done);
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int err = n < 0 ? errno : ENOSPC;
      // Never leave a torn event behind: cut back to the last whole one.
      if (::ftruncate(fd_, size_) == 0) (void)::lseek(fd_, size_, SEEK_SET);
      errno = err;
      return IoError(Errno("writing the observation log " + path_));
    }
    done += static_cast<size_t>(n);
  }
  size_ += static_cast<int64_t>(event.size());
  ++next_event_number_;
  if (unsynced_++ == 0) first_unsynced_ = std::chrono::steady_clock::now();
  return SyncIfDue();
}

Status EventLogWriter::SyncIfDue() {
  if (unsynced_ == 0) return Status::Ok();
  if (unsynced_ >= options_.fsync_every ||
      std::chrono::steady_clock::now() - first_unsynced_ >= options_.fsync_interval) {
    return Sync();
  }
  return Status::Ok();
}

Status EventLogWriter::Sync() {
  if (fd_ < 0) return FailedPrecondition(path_ + ": the log is closed");
  if (unsynced_ == 0) return Status::Ok();
  if (::fdatasync(fd_) != 0) return IoError(Errno("fdatasync of " + path_));
  unsynced_ = 0;
  return Status::Ok();
}

Status EventLogWriter::Close() {
  if (fd_ < 0) return Status::Ok();
  Status s = Sync();
  ::close(fd_);
  fd_ = -1;
  return s;
}

}  // namespace plumb::plumbd
