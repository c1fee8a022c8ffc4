// SPDX-License-Identifier: Apache-2.0
// The LCM log file format: reading (with resynchronization and checksum verification) and
// crash-safe appending.
#include "daemon/event_log.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <array>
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

// The CRC-32C table (reflected polynomial 0x82F63B78), built once.
const std::array<uint32_t, 256>& CrcTable() {
  static const std::array<uint32_t, 256> kTable = [] {
    std::array<uint32_t, 256> t{};
    for (uint32_t i = 0; i < 256; ++i) {
      uint32_t c = i;
      for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ 0x82F63B78u : c >> 1;
      t[i] = c;
    }
    return t;
  }();
  return kTable;
}

// An event as found in the file, with its byte range.
struct RawEvent {
  LogEvent event;
  size_t begin = 0;
  size_t end = 0;
  bool IsChecksum() const { return event.channel == kChecksumChannel; }
};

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

// Every whole event of `bytes`, resynchronizing over regions that do not parse (counted in
// out->skipped_bytes).
std::vector<RawEvent> ParseAll(const std::vector<uint8_t>& bytes, EventLogContents* out) {
  std::vector<RawEvent> raw;
  size_t pos = 0;
  while (pos < bytes.size()) {
    RawEvent r;
    size_t end = 0;
    if (ParseEvent(bytes, pos, &r.event, &end)) {
      r.begin = pos;
      r.end = end;
      raw.push_back(std::move(r));
      pos = end;
      continue;
    }
    // Resynchronize: the next sync word that starts a whole event.
    size_t next = pos + 1;
    bool found = false;
    for (; next + kHeaderBytes <= bytes.size(); ++next) {
      if (ReadBe(bytes.data() + next, 4) == kSyncWord && ParseEvent(bytes, next, &r.event, &end)) {
        found = true;
        break;
      }
    }
    if (!found) break;  // A torn tail: everything from the last whole event on.
    out->skipped_bytes += static_cast<int64_t>(next - pos);
    pos = next;
  }
  return raw;
}

// Whether `sum` (a checksum event right after `event`) matches the event's bytes.
bool ChecksumMatches(const std::vector<uint8_t>& bytes, const RawEvent& event,
                     const RawEvent& sum) {
  if (sum.event.data.size() != 4) return false;
  const uint32_t stored = static_cast<uint32_t>(ReadBe(sum.event.data.data(), 4));
  return stored == Crc32c(bytes.data() + event.begin, event.end - event.begin);
}

}  // namespace

uint32_t Crc32c(const void* data, size_t size, uint32_t crc) {
  const auto& table = CrcTable();
  const auto* p = static_cast<const uint8_t*>(data);
  crc = ~crc;
  for (size_t i = 0; i < size; ++i) crc = table[(crc ^ p[i]) & 0xffu] ^ (crc >> 8);
  return ~crc;
}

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
  std::vector<RawEvent> raw = ParseAll(bytes, &out);
  const bool checksummed =
      std::any_of(raw.begin(), raw.end(), [](const RawEvent& r) { return r.IsChecksum(); });
  auto drop = [&](const RawEvent& r, const std::string& why) {
    out.dropped_events.push_back(r.event.event_number);
    out.warnings.push_back(path + ": event " + std::to_string(r.event.event_number) + " (" +
                           r.event.channel + ", byte " + std::to_string(r.begin) + ") " + why +
                           ": dropped");
  };
  for (size_t i = 0; i < raw.size(); ++i) {
    RawEvent& r = raw[i];
    if (r.IsChecksum()) {  // A checksum whose event did not parse.
      out.warnings.push_back(path + ": checksum event " + std::to_string(r.event.event_number) +
                             " at byte " + std::to_string(r.begin) + " follows no whole event");
      continue;
    }
    const bool has_sum = i + 1 < raw.size() && raw[i + 1].IsChecksum() && raw[i + 1].begin == r.end;
    if (has_sum) {
      const bool match = ChecksumMatches(bytes, r, raw[i + 1]);
      ++i;
      if (!match) {
        drop(r, "fails its checksum");
        continue;
      }
      ++out.verified_events;
      out.valid_bytes = static_cast<int64_t>(raw[i].end);
    } else if (checksummed && i + 1 == raw.size()) {
      drop(r, "is the final event and has no checksum (a torn record)");
      continue;
    } else if (checksummed && raw[i + 1].begin != r.end) {
      // Not followed by a whole event: its lengths are likely corrupted, so is its content.
      drop(r, "has no checksum and bytes after it do not parse");
      continue;
    } else {
      ++out.unverified_events;
      out.valid_bytes = static_cast<int64_t>(r.end);
    }
    out.events.push_back(std::move(r.event));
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
  event.reserve(size_t{2} * kHeaderBytes + channel.size() + sizeof(kChecksumChannel) + size + 4);
  auto header = [&](size_t channel_size, size_t data_size) {
    WriteBe(kSyncWord, 4, &event);
    WriteBe(static_cast<uint64_t>(next_event_number_), 8, &event);
    WriteBe(static_cast<uint64_t>(timestamp_us), 8, &event);
    WriteBe(channel_size, 4, &event);
    WriteBe(data_size, 4, &event);
  };
  header(channel.size(), size);
  event.insert(event.end(), channel.begin(), channel.end());
  const auto* d = static_cast<const uint8_t*>(data);
  event.insert(event.end(), d, d + size);
  // The checksum event, in the same write(): a crash leaves both or neither in the page cache.
  const uint32_t crc = Crc32c(event.data(), event.size());
  const std::string sum_channel = kChecksumChannel;
  header(sum_channel.size(), 4);
  event.insert(event.end(), sum_channel.begin(), sum_channel.end());
  WriteBe(crc, 4, &event);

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
