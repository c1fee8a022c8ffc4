// SPDX-License-Identifier: Apache-2.0
// An append-only log of LCM events in the LCM log file format (what lcm-logger writes and
// lcm-logplayer replays): plumbd persists every accepted observation here as it arrives, so a
// crash or restart loses nothing, and `plumb solve --observations run.lcmlog` reads it back.
//
// Event layout (big-endian): uint32 sync word 0xEDA1DA01, int64 event number, int64 timestamp
// (microseconds), int32 channel length, int32 data length, channel bytes, data bytes.
//
// Checksums: EventLogWriter follows every event with a checksum event on kChecksumChannel (same
// event number and timestamp; data: the big-endian CRC-32C of the whole preceding event, sync word
// to last data byte), written with the same write() call. LCM's tools see it as one more channel
// (lcm-logplayer replays it; nobody subscribes to it). ReadEventLog verifies it and drops an event
// whose checksum fails, or the final event of a checksummed log when its checksum is missing (a
// torn record), each with a warning naming the event number. Events without a checksum (a log
// lcm-logger recorded) are accepted as they are and counted as unverified.
#pragma once

#include <chrono>
#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "solver/status.h"

namespace plumb::plumbd {

struct LogEvent {
  int64_t event_number = 0;
  int64_t timestamp_us = 0;
  std::string channel;
  std::vector<uint8_t> data;
};

// The channel of the checksum events (never returned by ReadEventLog).
inline constexpr char kChecksumChannel[] = "PLUMB_LOG_CRC32C";

// CRC-32C (Castagnoli) of `size` bytes, continuing from `crc` (0 to start).
uint32_t Crc32c(const void* data, size_t size, uint32_t crc = 0);

struct EventLogContents {
  // The accepted events (checksum events removed), in file order.
  std::vector<LogEvent> events;
  // Bytes up to the end of the last accepted event (with its checksum event). A torn tail (a
  // crash mid-write), a final event that failed its checksum or garbage after it is everything
  // from here to file_bytes.
  int64_t valid_bytes = 0;
  int64_t file_bytes = 0;
  // Bytes skipped between events because they did not parse (a corrupted region in the middle;
  // reading resynchronizes on the next sync word, as LCM's own reader does).
  int64_t skipped_bytes = 0;
  int64_t verified_events = 0;    // Accepted with a matching checksum.
  int64_t unverified_events = 0;  // Accepted without a checksum (not written by EventLogWriter).
  // Event numbers of the events dropped: checksum mismatch, or the final event of a checksummed
  // log without its checksum. One line per dropped event (or orphan checksum) in `warnings`.
  std::vector<int64_t> dropped_events;
  std::vector<std::string> warnings;
};

// Reads every complete event of an LCM log, verifying the checksums. kNotFound when the file does
// not exist; a torn tail or a failed checksum is not an error (see valid_bytes, dropped_events).
StatusOr<EventLogContents> ReadEventLog(const std::string& path);

struct EventLogWriterOptions {
  int fsync_every = 256;                          // fdatasync after this many events...
  std::chrono::milliseconds fsync_interval{500};  // ...or this long after the first unsynced one.
};

// Appends events to a log file. Each event and its checksum event are written with one write()
// call, so a crash (even
// SIGKILL) leaves whole events in the page cache; fdatasync in batches protects against power
// loss. When a write fails (disk full, file size limit, I/O error) the file is truncated back to
// the last whole event, so it is never left torn, and the error is returned. Not thread-safe.
class EventLogWriter {
 public:
  // Opens (creating) `path` for appending. An existing file is scanned: a torn tail (or a final
  // event whose checksum fails) is cut off, and numbering continues after its last event.
  static StatusOr<std::unique_ptr<EventLogWriter>> Open(const std::string& path,
                                                        EventLogWriterOptions options = {});
  ~EventLogWriter();
  EventLogWriter(const EventLogWriter&) = delete;
  EventLogWriter& operator=(const EventLogWriter&) = delete;

  Status Append(const std::string& channel, int64_t timestamp_us, const void* data, size_t size);
  // fdatasync when a batch is due (count or age); call it from the main loop as well.
  Status SyncIfDue();
  Status Sync();
  // Syncs and closes; later calls fail.
  Status Close();

  const std::string& path() const { return path_; }
  int64_t events_written() const { return next_event_number_; }
  int64_t bytes() const { return size_; }
  int64_t unsynced_events() const { return unsynced_; }

 private:
  EventLogWriter(std::string path, int fd, int64_t size, int64_t next_event,
                 EventLogWriterOptions options);

  std::string path_;
  int fd_ = -1;
  int64_t size_ = 0;
  int64_t next_event_number_ = 0;
  int64_t unsynced_ = 0;
  std::chrono::steady_clock::time_point first_unsynced_;
  EventLogWriterOptions options_;
};

}  // namespace plumb::plumbd
