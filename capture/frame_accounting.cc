// SPDX-License-Identifier: Apache-2.0
// FrameAccounting: the frame counters every hardware backend keeps.
#include "capture/frame_accounting.h"

namespace plumb {

void FrameAccounting::Restart(int counter_bits, bool skips_zero) {
  unwrapper_ = CounterUnwrapper(counter_bits, skips_zero);
  std::lock_guard<std::mutex> lock(mutex_);
  stats_ = CaptureStats();
}

uint64_t FrameAccounting::Sequence(uint64_t raw) {
  uint64_t gap = 0;
  bool late = false;
  const uint64_t sequence = unwrapper_.Unwrap(raw, &gap, &late);
  std::lock_guard<std::mutex> lock(mutex_);
  stats_.frames_dropped += gap;
  // A late frame (emitted after newer ones, typically once its packets timed out) was counted as
  // dropped by the gap its absence left: it is accounted for by the caller instead.
  if (late && stats_.frames_dropped > 0) --stats_.frames_dropped;
  return sequence;
}

void FrameAccounting::CountIncomplete() {
  std::lock_guard<std::mutex> lock(mutex_);
  ++stats_.frames_incomplete;
}

void FrameAccounting::CountTimeout() {
  std::lock_guard<std::mutex> lock(mutex_);
  ++stats_.timeouts;
}

void FrameAccounting::CountDelivered(const Frame& frame) {
  std::lock_guard<std::mutex> lock(mutex_);
  ++stats_.frames_delivered;
  stats_.last_sequence = frame.sequence;
  stats_.last_timestamp_ns = frame.timestamp_ns;
}

CaptureStats FrameAccounting::stats() const {
  std::lock_guard<std::mutex> lock(mutex_);
  return stats_;
}

}  // namespace plumb
