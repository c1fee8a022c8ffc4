// SPDX-License-Identifier: Apache-2.0
// Tests of the observation log: round trip, interoperability with LCM's own log reader, torn
// tails cut on reopen, corrupted records caught by their checksum, resynchronization over
// garbage, and a write that fails on a full file system leaving the log intact.
#include "daemon/event_log.h"

#include <gtest/gtest.h>
#include <sys/resource.h>
#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <lcm/lcm-cpp.hpp>
#include <random>

namespace plumb::plumbd {
namespace {

std::string TempPath(const std::string& name) {
  const std::string dir = ::testing::TempDir() + "/event_log_test_" + std::to_string(::getpid());
  std::filesystem::create_directories(dir);
  std::string p = dir + "/" + name;
  std::filesystem::remove(p);
  return p;
}

std::vector<uint8_t> Payload(int i) {
  std::vector<uint8_t> p(static_cast<size_t>(10 + i % 50));
  for (size_t k = 0; k < p.size(); ++k) p[k] = static_cast<uint8_t>(i * 31 + k);
  return p;
}

TEST(EventLogTest, RoundTripAndLcmReadsIt) {
  const std::string path = TempPath("roundtrip.lcmlog");
  {
    auto w = EventLogWriter::Open(path, {4, std::chrono::milliseconds(1000)});
    ASSERT_TRUE(w.ok()) << w.status().ToString();
    for (int i = 0; i < 100; ++i) {
      const auto p = Payload(i);
      ASSERT_TRUE(
          (*w)->Append(i % 2 ? "PLUMB_OBSERVATIONS" : "OTHER", 1000 + i, p.data(), p.size()).ok());
      EXPECT_LT((*w)->unsynced_events(), 4);  // Batches of 4 are synced as they fill.
    }
    ASSERT_TRUE((*w)->Close().ok());
  }
  const auto log = ReadEventLog(path);
  ASSERT_TRUE(log.ok());
  ASSERT_EQ(log->events.size(), 100u);
  EXPECT_EQ(log->valid_bytes, log->file_bytes);
  EXPECT_EQ(log->events[7].channel, "PLUMB_OBSERVATIONS");
  EXPECT_EQ(log->events[7].timestamp_us, 1007);
  EXPECT_EQ(log->events[7].data, Payload(7));

  EXPECT_EQ(log->verified_events, 100);
  EXPECT_EQ(log->unverified_events, 0);
  EXPECT_TRUE(log->dropped_events.empty());

  // LCM's own reader (what lcm-logplayer uses) sees the same events, each followed by its
  // checksum event (same number and timestamp, on a channel of its own).
  lcm::LogFile lf(path, "r");
  ASSERT_TRUE(lf.good());
  int n = 0;
  for (const lcm::LogEvent* e = lf.readNextEvent(); e != nullptr; e = lf.readNextEvent(), ++n) {
    ASSERT_LT(n, 200);
    const int i = n / 2;
    EXPECT_EQ(e->eventnum, i);
    EXPECT_EQ(e->timestamp, 1000 + i);
    if (n % 2 == 1) {
      EXPECT_EQ(e->channel, kChecksumChannel);
      EXPECT_EQ(e->datalen, 4);
      continue;
    }
    ASSERT_EQ(e->datalen, static_cast<int32_t>(Payload(i).size()));
    EXPECT_EQ(0, std::memcmp(e->data, Payload(i).data(), Payload(i).size()));
  }
  EXPECT_EQ(n, 200);
}

TEST(EventLogTest, Crc32cMatchesTheStandardCheckValue) {
  // The check value of CRC-32C (RFC 3720, appendix B.4): "123456789" -> 0xE3069283.
  EXPECT_EQ(Crc32c("123456789", 9), 0xE3069283u);
  EXPECT_EQ(Crc32c("6789", 4, Crc32c("12345", 5)), 0xE3069283u);  // Continued.
}

// Every flipped byte of a record's data or header (not its sync word, whose loss makes the
// reader resynchronize) is detected: the event is dropped with a warning naming its number, and
// the events around it survive.
TEST(EventLogTest, CorruptedRecordFailsItsChecksumAndIsDropped) {
  const std::string path = TempPath("crc.lcmlog");
  std::vector<size_t> offsets;  // Start of each record.
  {
    auto w = EventLogWriter::Open(path);
    ASSERT_TRUE(w.ok());
    for (int i = 0; i < 5; ++i) {
      offsets.push_back(static_cast<size_t>((*w)->bytes()));
      const auto p = Payload(i);
      ASSERT_TRUE((*w)->Append("PLUMB_OBSERVATIONS", 100 + i, p.data(), p.size()).ok());
    }
    offsets.push_back(static_cast<size_t>((*w)->bytes()));
  }
  std::ifstream in(path, std::ios::binary);
  const std::string good((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const size_t event_bytes = 28 + std::strlen("PLUMB_OBSERVATIONS") + Payload(2).size();
  for (size_t k = 4; k < event_bytes; ++k) {
    std::string bad = good;
    bad[offsets[2] + k] = static_cast<char>(bad[offsets[2] + k] ^ 0x10);
    std::ofstream(path, std::ios::binary | std::ios::trunc) << bad;
    auto log = ReadEventLog(path);
    ASSERT_TRUE(log.ok());
    SCOPED_TRACE("byte " + std::to_string(k));
    // A flipped length makes the event unparsable (resynchronized over) instead of failing the
    // checksum; either way event 2 is gone and the others are intact.
    ASSERT_EQ(log->events.size(), 4u);
    for (const LogEvent& e : log->events) {
      EXPECT_NE(e.event_number, 2);
      EXPECT_EQ(e.data, Payload(static_cast<int>(e.event_number)));
    }
    if (log->skipped_bytes == 0) {
      ASSERT_EQ(log->dropped_events.size(), 1u);
      ASSERT_FALSE(log->warnings.empty());
      EXPECT_NE(log->warnings[0].find("checksum"), std::string::npos) << log->warnings[0];
      if (k >= 12) {  // Bytes 4..11 are the event number itself.
        EXPECT_EQ(log->dropped_events[0], 2);
        EXPECT_NE(log->warnings[0].find("event 2 "), std::string::npos) << log->warnings[0];
      }
    }
    EXPECT_EQ(log->valid_bytes, log->file_bytes);  // The last record is whole and good.
  }
}

// A bit flipped in the final record: the checksum catches it, the record is dropped and reopening
// cuts it, so appending continues after the last good event.
TEST(EventLogTest, CorruptedFinalRecordIsCutOnReopen) {
  const std::string path = TempPath("crc_final.lcmlog");
  {
    auto w = EventLogWriter::Open(path);
    ASSERT_TRUE(w.ok());
    for (int i = 0; i < 3; ++i) {
      const auto p = Payload(i);
      ASSERT_TRUE((*w)->Append("C", i, p.data(), p.size()).ok());
    }
  }
  {
    std::fstream f(path, std::ios::binary | std::ios::in | std::ios::out);
    // Inside the last event's data, just before its checksum event (28 + 16 + 4 bytes).
    f.seekp(-(28 + 16 + 4 + 5), std::ios::end);
    f.put('\x7f');
  }
  auto log = ReadEventLog(path);
  ASSERT_TRUE(log.ok());
  EXPECT_EQ(log->events.size(), 2u);
  ASSERT_EQ(log->dropped_events, std::vector<int64_t>{2});
  EXPECT_LT(log->valid_bytes, log->file_bytes);
  {
    auto w = EventLogWriter::Open(path);
    ASSERT_TRUE(w.ok());
    EXPECT_EQ((*w)->events_written(), 2);
    const auto p = Payload(9);
    ASSERT_TRUE((*w)->Append("C", 9, p.data(), p.size()).ok());
  }
  log = ReadEventLog(path);
  ASSERT_TRUE(log.ok());
  ASSERT_EQ(log->events.size(), 3u);
  EXPECT_EQ(log->events[2].data, Payload(9));
  EXPECT_TRUE(log->dropped_events.empty());
  EXPECT_EQ(log->valid_bytes, log->file_bytes);
}

TEST(EventLogTest, ReadsALogThatLcmWrote) {
  const std::string path = TempPath("by_lcm.lcmlog");
  {
    lcm::LogFile lf(path, "w");
    ASSERT_TRUE(lf.good());
    for (int i = 0; i < 10; ++i) {
      auto p = Payload(i);
      lcm::LogEvent e;
      e.eventnum = i;
      e.timestamp = 5000 + i;
      e.channel = "CH" + std::to_string(i);
      e.datalen = static_cast<int32_t>(p.size());
      e.data = p.data();
      ASSERT_EQ(lf.writeEvent(&e), 0);
    }
  }
  const auto log = ReadEventLog(path);
  ASSERT_TRUE(log.ok());
  ASSERT_EQ(log->events.size(), 10u);
  EXPECT_EQ(log->unverified_events, 10);  // No checksums in it: accepted as they are.
  EXPECT_TRUE(log->dropped_events.empty());
  EXPECT_EQ(log->events[9].channel, "CH9");
  EXPECT_EQ(log->events[9].data, Payload(9));
}

TEST(EventLogTest, TornTailIsCutAndNumberingContinues) {
  const std::string path = TempPath("torn.lcmlog");
  {
    auto w = EventLogWriter::Open(path);
    ASSERT_TRUE(w.ok());
    for (int i = 0; i < 5; ++i) {
      const auto p = Payload(i);
      ASSERT_TRUE((*w)->Append("C", i, p.data(), p.size()).ok());
    }
  }
  const auto whole = std::filesystem::file_size(path);
  std::filesystem::resize_file(path, whole - 7);  // A crash in the middle of the last write.
  auto log = ReadEventLog(path);
  ASSERT_TRUE(log.ok());
  EXPECT_EQ(log->events.size(), 4u);
  EXPECT_LT(log->valid_bytes, log->file_bytes);
  {
    auto w = EventLogWriter::Open(path);
    ASSERT_TRUE(w.ok());
    EXPECT_EQ((*w)->events_written(), 4);
    const auto p = Payload(99);
    ASSERT_TRUE((*w)->Append("C", 99, p.data(), p.size()).ok());
  }
  log = ReadEventLog(path);
  ASSERT_TRUE(log.ok());
  ASSERT_EQ(log->events.size(), 5u);
  EXPECT_EQ(log->events[4].event_number, 4);
  EXPECT_EQ(log->events[4].data, Payload(99));
  EXPECT_EQ(log->valid_bytes, log->file_bytes);
}

TEST(EventLogTest, GarbageInTheMiddleIsSkipped) {
  const std::string path = TempPath("garbage.lcmlog");
  {
    auto w = EventLogWriter::Open(path);
    ASSERT_TRUE(w.ok());
    const auto p = Payload(1);
    ASSERT_TRUE((*w)->Append("C", 1, p.data(), p.size()).ok());
  }
  {
    std::ofstream out(path, std::ios::binary | std::ios::app);
    std::mt19937 rng(7);
    for (int i = 0; i < 300; ++i) out.put(static_cast<char>(rng()));
  }
  {
    auto w = EventLogWriter::Open(path);  // Cuts the garbage: it is a tail.
    ASSERT_TRUE(w.ok());
  }
  auto log = ReadEventLog(path);
  ASSERT_TRUE(log.ok());
  EXPECT_EQ(log->events.size(), 1u);
  EXPECT_EQ(log->file_bytes, log->valid_bytes);

  // Garbage between two whole events is skipped, both events survive.
  std::ifstream in(path, std::ios::binary);
  std::string first((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out << first << "0123456789garbage" << first;
  out.close();
  log = ReadEventLog(path);
  ASSERT_TRUE(log.ok());
  EXPECT_EQ(log->events.size(), 2u);
  EXPECT_EQ(log->skipped_bytes, 17);
}

TEST(EventLogTest, FailedWriteLeavesNoTornEvent) {
  // RLIMIT_FSIZE makes write() fail with EFBIG part-way, as a full disk does with ENOSPC.
  const std::string path = TempPath("full.lcmlog");
  std::signal(SIGXFSZ, SIG_IGN);
  rlimit old{};
  ASSERT_EQ(getrlimit(RLIMIT_FSIZE, &old), 0);
  rlimit small = old;
  small.rlim_cur = 1000;
  auto w = EventLogWriter::Open(path);
  ASSERT_TRUE(w.ok());
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &small), 0);
  int ok = 0;
  Status failure;
  for (int i = 0; i < 100; ++i) {
    const auto p = Payload(i);
    failure = (*w)->Append("PLUMB_OBSERVATIONS", i, p.data(), p.size());
    if (!failure.ok()) break;
    ++ok;
  }
  ASSERT_EQ(setrlimit(RLIMIT_FSIZE, &old), 0);
  ASSERT_FALSE(failure.ok());
  EXPECT_EQ(failure.code(), StatusCode::kIoError);
  EXPECT_NE(failure.message().find(path), std::string::npos);
  EXPECT_GT(ok, 5);
  const auto log = ReadEventLog(path);
  ASSERT_TRUE(log.ok());
  EXPECT_EQ(static_cast<int>(log->events.size()), ok);
  EXPECT_EQ(log->valid_bytes, log->file_bytes);  // Nothing torn.
  // Once there is room again, appending continues.
  const auto p = Payload(500);
  EXPECT_TRUE((*w)->Append("PLUMB_OBSERVATIONS", 500, p.data(), p.size()).ok());
  EXPECT_EQ(ReadEventLog(path)->events.size(), static_cast<size_t>(ok + 1));
}

TEST(EventLogTest, MissingFileIsNotFound) {
  const auto log = ReadEventLog("/nonexistent/x.lcmlog");
  ASSERT_FALSE(log.ok());
  EXPECT_EQ(log.status().code(), StatusCode::kNotFound);
}

}  // namespace
}  // namespace plumb::plumbd
