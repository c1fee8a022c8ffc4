// SPDX-License-Identifier: Apache-2.0
// FrameAccounting: drops from sequence gaps, late frames taken back, restart.
#include "capture/frame_accounting.h"

#include <gtest/gtest.h>

namespace plumb {
namespace {

Frame FrameAt(uint64_t sequence, int64_t timestamp_ns) {
  Frame f;
  f.sequence = sequence;
  f.timestamp_ns = timestamp_ns;
  return f;
}

TEST(FrameAccountingTest, GapsAreDropsAndLateFramesAreTakenBack) {
  FrameAccounting a;
  a.Restart(16, true);
  for (const uint64_t raw : {10u, 11u, 14u}) a.CountDelivered(FrameAt(a.Sequence(raw), 0));
  EXPECT_EQ(a.stats().frames_dropped, 2u);  // 12 and 13.
  // 12 arrives after 14 (its packets were late): it was not lost after all.
  a.CountDelivered(FrameAt(a.Sequence(12), 0));
  const CaptureStats s = a.stats();
  EXPECT_EQ(s.frames_dropped, 1u);
  EXPECT_EQ(s.frames_delivered, 4u);
  // Every sequence number from 10 to 14 is accounted for exactly once.
  EXPECT_EQ(s.frames_delivered + s.frames_dropped + s.frames_incomplete, 5u);
}

TEST(FrameAccountingTest, WrapsTheDeviceCounterAndSkipsZero) {
  FrameAccounting a;
  a.Restart(16, true);
  const uint64_t first = a.Sequence(65534);
  const uint64_t second = a.Sequence(65535);
  const uint64_t third = a.Sequence(1);  // GigE Vision block ids go 65535 -> 1.
  EXPECT_EQ(second, first + 1);
  EXPECT_EQ(third, second + 1);
  EXPECT_EQ(a.stats().frames_dropped, 0u);
}

TEST(FrameAccountingTest, CountsAndRestart) {
  FrameAccounting a;
  a.Restart(32, false);
  a.CountTimeout();
  a.CountIncomplete();
  a.CountDelivered(FrameAt(a.Sequence(7), 123));
  CaptureStats s = a.stats();
  EXPECT_EQ(s.timeouts, 1u);
  EXPECT_EQ(s.frames_incomplete, 1u);
  EXPECT_EQ(s.frames_delivered, 1u);
  EXPECT_EQ(s.last_timestamp_ns, 123);
  a.Restart(32, false);
  s = a.stats();
  EXPECT_EQ(s.frames_delivered + s.frames_dropped + s.frames_incomplete + s.timeouts, 0u);
  EXPECT_EQ(s.last_timestamp_ns, -1);
  // A restarted counter starts anew: no gap from the previous run's 7.
  a.Sequence(1000);
  EXPECT_EQ(a.stats().frames_dropped, 0u);
}

}  // namespace
}  // namespace plumb
