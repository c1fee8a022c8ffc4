// SPDX-License-Identifier: Apache-2.0
// Tests of the device-to-host clock mapping and of counter unwrapping.
#include "capture/device_clock.h"

#include <gtest/gtest.h>

#include <random>

namespace plumb {
namespace {

TEST(DeviceClockMapperTest, FollowsTheLowerEnvelopeOfArrivalLatency) {
  // Device clock = host clock - 5 s, plus 20 ppm drift. Arrival latency: 300 us minimum plus an
  // exponential tail of mean 2 ms (a loaded network); the mapping must sit near the minimum.
  std::mt19937 rng(3);
  std::exponential_distribution<double> tail(1.0 / 2e6);
  DeviceClockMapper mapper(2'000'000'000);
  const int64_t host0 = 1'700'000'000'000'000'000;
  double worst_after_warmup = 0;
  for (int k = 0; k < 3000; ++k) {
    const int64_t host_exposure = host0 + k * 10'000'000LL;  // 100 Hz.
    const int64_t device = static_cast<int64_t>((host_exposure - host0) * (1.0 + 20e-6)) + 1'000;
    const int64_t arrival = host_exposure + 300'000 + static_cast<int64_t>(tail(rng));
    const int64_t mapped = mapper.Map(device, arrival);
    if (k > 300) {
      // Error = mapped - true exposure time: min latency (300 us) + drift within the window
      // (20 ppm * 2 s = 40 us) + how far the window's best sample lies above the minimum (the
      // minimum of 200 exponentials of mean 2 ms is exponential of mean 10 us: 80 us is 8 means).
      worst_after_warmup = std::max(worst_after_warmup, std::abs(double(mapped - host_exposure)));
    }
  }
  // The raw arrival time would be off by 2.3 ms on average.
  EXPECT_LT(worst_after_warmup, 300'000 + 40'000 + 80'000);
  EXPECT_GT(worst_after_warmup, 250'000);  // The minimum latency itself cannot be seen.
}

TEST(DeviceClockMapperTest, RestartsWhenTheDeviceClockJumpsBack) {
  DeviceClockMapper mapper(1'000'000'000);
  EXPECT_EQ(mapper.Map(10'000'000'000, 50'000'000'000), 50'000'000'000);
  EXPECT_EQ(mapper.Map(10'010'000'000, 50'010'000'100), 50'010'000'000);
  // Camera reset: its clock starts again near zero.
  EXPECT_EQ(mapper.Map(1'000'000, 60'000'000'000), 60'000'000'000);
  EXPECT_EQ(mapper.offset_ns(), 60'000'000'000 - 1'000'000);
}

TEST(CounterUnwrapperTest, GigEBlockIdsWrapOverTheReservedZero) {
  CounterUnwrapper u(16, /*skips_zero=*/true);
  uint64_t gap = 99;
  EXPECT_EQ(u.Unwrap(65534, &gap), 65534u);
  EXPECT_EQ(gap, 0u);
  EXPECT_EQ(u.Unwrap(65535, &gap), 65535u);
  EXPECT_EQ(gap, 0u);
  EXPECT_EQ(u.Unwrap(1, &gap), 65536u);  // 65535 -> 1 is consecutive.
  EXPECT_EQ(gap, 0u);
  EXPECT_EQ(u.Unwrap(4, &gap), 65539u);  // 2 and 3 lost.
  EXPECT_EQ(gap, 2u);
  EXPECT_EQ(u.Unwrap(4, &gap), 65539u);  // A repeat is no gap.
  EXPECT_EQ(gap, 0u);
}

TEST(CounterUnwrapperTest, ThirtyTwoBitSequenceAndLostFramesAcrossTheWrap) {
  CounterUnwrapper u(32, false);
  uint64_t gap = 0;
  EXPECT_EQ(u.Unwrap(0xfffffffeu, &gap), 0xfffffffeull);
  EXPECT_EQ(u.Unwrap(1, &gap), 0x100000001ull);  // 0xffffffff and 0 lost.
  EXPECT_EQ(gap, 2u);
  // A small step back is a reordering, not four billion lost frames.
  EXPECT_EQ(u.Unwrap(0, &gap), 0x100000000ull);
  EXPECT_EQ(gap, 0u);
}

TEST(CounterUnwrapperTest, ALateFrameIsFlaggedAndDoesNotMoveTheCounterBack) {
  // GigE Vision streams emit a frame with missing packets after newer complete ones (the
  // receiver waits for resends): 10, 12, 11 (late), 13. 11 was counted in the gap at 12; 13 is
  // consecutive to 12, not a second gap.
  CounterUnwrapper u(16, /*skips_zero=*/true);
  uint64_t gap = 0;
  bool late = true;
  EXPECT_EQ(u.Unwrap(10, &gap, &late), 10u);
  EXPECT_FALSE(late);
  EXPECT_EQ(u.Unwrap(12, &gap, &late), 12u);
  EXPECT_EQ(gap, 1u);
  EXPECT_FALSE(late);
  EXPECT_EQ(u.Unwrap(11, &gap, &late), 11u);
  EXPECT_EQ(gap, 0u);
  EXPECT_TRUE(late);
  EXPECT_EQ(u.Unwrap(13, &gap, &late), 13u);
  EXPECT_EQ(gap, 0u);
  EXPECT_FALSE(late);
  // Across the reserved zero: 65535, 2, 1 (late).
  CounterUnwrapper w(16, true);
  w.Unwrap(65535);
  EXPECT_EQ(w.Unwrap(2, &gap, &late), 65537u);
  EXPECT_EQ(gap, 1u);
  EXPECT_EQ(w.Unwrap(1, &gap, &late), 65536u);
  EXPECT_TRUE(late);
  // A step far back (a restarted counter) is not a late frame.
  EXPECT_EQ(w.Unwrap(40000, &gap, &late), 40000u);
  EXPECT_FALSE(late);
}

TEST(HostClockTest, OffsetsAreConsistent) {
  const int64_t offset = RealtimeMinusMonotonicNs();
  const int64_t mono = MonotonicNowNs();
  const int64_t real = RealtimeNowNs();
  EXPECT_LT(std::llabs(mono + offset - real), 1'000'000);
  EXPECT_LT(std::llabs(BoottimeNowNs() + RealtimeMinusBoottimeNs() - RealtimeNowNs()), 1'000'000);
}

}  // namespace
}  // namespace plumb
