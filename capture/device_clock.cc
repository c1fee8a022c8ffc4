// SPDX-License-Identifier: Apache-2.0
// Host clock reads, the device-to-host clock mapping and counter unwrapping.
#include "capture/device_clock.h"

#include <time.h>

namespace plumb {
namespace {

int64_t ReadClock(clockid_t id) {
  timespec ts{};
  clock_gettime(id, &ts);
  return static_cast<int64_t>(ts.tv_sec) * 1'000'000'000 + ts.tv_nsec;
}

int64_t RealtimeMinus(clockid_t id) {
  // Bracket the other clock between two realtime reads; keep the tightest of three tries.
  int64_t best_width = INT64_MAX;
  int64_t best = 0;
  for (int i = 0; i < 3; ++i) {
    const int64_t r0 = ReadClock(CLOCK_REALTIME);
    const int64_t o = ReadClock(id);
    const int64_t r1 = ReadClock(CLOCK_REALTIME);
    if (r1 - r0 < best_width) {
      best_width = r1 - r0;
      best = r0 + (r1 - r0) / 2 - o;
    }
  }
  return best;
}

}  // namespace

int64_t RealtimeNowNs() { return ReadClock(CLOCK_REALTIME); }
int64_t MonotonicNowNs() { return ReadClock(CLOCK_MONOTONIC); }
int64_t BoottimeNowNs() { return ReadClock(CLOCK_BOOTTIME); }
int64_t RealtimeMinusMonotonicNs() { return RealtimeMinus(CLOCK_MONOTONIC); }
int64_t RealtimeMinusBoottimeNs() { return RealtimeMinus(CLOCK_BOOTTIME); }

void DeviceClockMapper::Reset() {
  window_.clear();
  initialized_ = false;
  offset_ns_ = 0;
}

int64_t DeviceClockMapper::Map(int64_t device_ns, int64_t host_arrival_ns) {
  if (initialized_ && device_ns < last_device_ns_ - window_ns_ / 4) Reset();  // Clock restarted.
  initialized_ = true;
  last_device_ns_ = device_ns;
  const Sample s{device_ns, host_arrival_ns - device_ns};
  while (!window_.empty() && window_.back().offset_ns >= s.offset_ns) window_.pop_back();
  window_.push_back(s);
  while (window_.front().device_ns < device_ns - window_ns_) window_.pop_front();
  offset_ns_ = window_.front().offset_ns;
  return device_ns + offset_ns_;
}

CounterUnwrapper::CounterUnwrapper(int bits, bool skips_zero)
    : bits_(bits < 1 ? 1 : (bits > 64 ? 64 : bits)), skips_zero_(skips_zero) {}

uint64_t CounterUnwrapper::Unwrap(uint64_t raw, uint64_t* gap, bool* late) {
  if (gap != nullptr) *gap = 0;
  if (late != nullptr) *late = false;
  const uint64_t mask = bits_ == 64 ? ~uint64_t{0} : ((uint64_t{1} << bits_) - 1);
  raw &= mask;
  if (!initialized_) {
    initialized_ = true;
    last_raw_ = raw;
    value_ = raw;
    return value_;
  }
  uint64_t delta = (raw - last_raw_) & mask;
  const uint64_t half = bits_ == 64 ? (uint64_t{1} << 63) : (uint64_t{1} << (bits_ - 1));
  if (delta == 0) return value_;  // The same frame again.
  if (delta >= half) {
    // Backwards: a reordered old frame, or a restarted device. No gap, no wrap.
    uint64_t back = (mask - delta) + 1;
    if (skips_zero_ && raw > last_raw_ && back > 1) --back;  // Back over the reserved 0.
    if (back <= kMaxReorder) {
      if (late != nullptr) *late = true;
      return value_ >= back ? value_ - back : 0;
    }
    last_raw_ = raw;
    value_ = value_ >= back ? value_ - back : 0;
    return value_;
  }
  if (skips_zero_ && raw < last_raw_ && delta > 1) --delta;  // Passed over the reserved 0.
  if (gap != nullptr) *gap = delta - 1;
  last_raw_ = raw;
  value_ += delta;
  return value_;
}

}  // namespace plumb
