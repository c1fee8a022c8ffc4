// SPDX-License-Identifier: Apache-2.0
// The frame counters of one source (CaptureStats), counted one way by every hardware backend:
// sequence gaps are drops, a late frame takes back the drop its gap counted, and the grab thread
// counts while any thread reads.
#pragma once

#include <cstdint>
#include <mutex>

#include "capture/device_clock.h"
#include "capture/frame_source.h"

namespace plumb {

// Counts for one camera between Start() and Stop(). The counting calls come from the camera's
// grab thread; stats() may be called from any thread.
class FrameAccounting {
 public:
  // Restarts the counts and the sequence counter: `counter_bits` is the width of the device's
  // frame counter, `skips_zero` as in CounterUnwrapper.
  void Restart(int counter_bits, bool skips_zero);

  // The 64-bit sequence number of the device counter value `raw`. The values skipped since the
  // highest one are counted as dropped; a late frame (one that such a gap counted) is taken back
  // from the drops, since it arrived after all.
  uint64_t Sequence(uint64_t raw);

  void CountIncomplete();
  void CountTimeout();
  // `frame` was handed to the caller: delivered, and the last sequence and timestamp.
  void CountDelivered(const Frame& frame);

  CaptureStats stats() const;

 private:
  CounterUnwrapper unwrapper_;  // Grab thread only.
  mutable std::mutex mutex_;    // stats_.
  CaptureStats stats_;
};

}  // namespace plumb
