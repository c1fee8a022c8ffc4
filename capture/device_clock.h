// SPDX-License-Identifier: Apache-2.0
// Mapping camera and kernel clocks onto host CLOCK_REALTIME, the clock every Frame carries, and
// unwrapping short hardware frame counters into 64-bit sequence numbers.
#pragma once

#include <cstdint>
#include <deque>

namespace plumb {

// Host clocks, nanoseconds.
int64_t RealtimeNowNs();
int64_t MonotonicNowNs();
int64_t BoottimeNowNs();

// The current offset realtime - `clock` (CLOCK_MONOTONIC or CLOCK_BOOTTIME), ns, read between two
// realtime samples to bound the error by the syscall time (tens of ns). Changes when NTP steps
// the realtime clock, so it is read per frame, not cached.
int64_t RealtimeMinusMonotonicNs();
int64_t RealtimeMinusBoottimeNs();

// Maps a free-running device clock (a GigE Vision timestamp counter) onto host realtime from
// pairs (device time of the exposure, host time of arrival). Arrival is later than the exposure
// by the transfer latency, which varies; its minimum over a window is the most stable estimate
// of the offset, so the mapping follows the lower envelope of (host - device) over the last
// `window_ns` of device time (short enough that clock drift, ~50 ppm, stays far below the frame
// period). The residual bias is the minimum transfer latency. A device clock that jumps back
// (a camera reset) restarts the estimate.
// Not thread-safe (one per camera, used from its grab thread).
class DeviceClockMapper {
 public:
  explicit DeviceClockMapper(int64_t window_ns = 2'000'000'000) : window_ns_(window_ns) {}

  // Adds a pair and returns the host time of `device_ns`.
  int64_t Map(int64_t device_ns, int64_t host_arrival_ns);
  // Host time of a device time with the current estimate (after at least one Map()).
  int64_t ToHost(int64_t device_ns) const { return device_ns + offset_ns_; }
  int64_t offset_ns() const { return offset_ns_; }
  void Reset();

 private:
  struct Sample {
    int64_t device_ns;
    int64_t offset_ns;  // host - device.
  };
  int64_t window_ns_;
  std::deque<Sample> window_;  // Monotone deque: increasing offsets, for the sliding minimum.
  int64_t offset_ns_ = 0;
  bool initialized_ = false;
  int64_t last_device_ns_ = 0;
};

// Extends a counter of `bits` bits (16 for GigE Vision 1.x block ids, 32 for V4L2 sequence) to 64
// bits across wrap-arounds. A jump backwards by more than half the range is a wrap; a smaller one
// is a reordering or a device restart and is returned as is (no gap).
class CounterUnwrapper {
 public:
  // `skips_zero`: the counter goes max -> 1 (GigE Vision block id 0 is reserved).
  explicit CounterUnwrapper(int bits = 64, bool skips_zero = false);

  // The 64-bit value of `raw`; `*gap` (optional) receives the number of values skipped since the
  // highest value seen (0 for consecutive values). A value a little below the highest one (at most
  // kMaxReorder back) is a late, reordered frame: `*late` (optional) is set, the highest value is
  // kept, and the frame is one that an earlier `*gap` counted. A larger step back is a restarted
  // counter.
  uint64_t Unwrap(uint64_t raw, uint64_t* gap = nullptr, bool* late = nullptr);

  static constexpr uint64_t kMaxReorder = 1024;
  void Reset() { initialized_ = false; }

 private:
  int bits_;
  bool skips_zero_;
  bool initialized_ = false;
  uint64_t last_raw_ = 0;
  uint64_t value_ = 0;
};

}  // namespace plumb
