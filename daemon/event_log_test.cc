// SPDX-License-Identifier: Apache-2.0
// Tests of the observation log: round trip, interoperability with LCM's own log reader, torn
// tails cut on reopen, resynchronization over garbage, and a write that fails on a full file
// system leaving the log intact.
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
  const std::string p = dir + "/" + name;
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

  // LCM's own reader (what lcm-logplayer uses) sees the same events.
  lcm::LogFile lf(path, "r");
  ASSERT_TRUE(lf.good());
  int n = 0;
  for (const lcm::LogEvent* e = lf.readNextEvent(); e != nullptr; e = lf.readNextEvent(), ++n) {
    ASSERT_LT(n, 100);
    EXPECT_EQ(e->eventnum, n);
    EXPECT_EQ(e->timestamp, 1000 + n);
    ASSERT_EQ(e->datalen, static_cast<int32_t>(Payload(n).size()));
    EXPECT_EQ(0, std::memcmp(e->data, Payload(n).data(), Payload(n).size()));
  }
  EXPECT_EQ(n, 100);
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
