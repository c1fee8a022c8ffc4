// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: status packets as plumbd receives them on PLUMB_STATUS and PLUMB_STATUS_V2
// from other instances, status_t or status_v2_t, and as its clients decode PLUMB_STATUS_V4's
// status_v4_t (safe decoding; every per-camera array as long as num_cameras, which the daemon
// and the clients index; a decoded message re-encodes to the same bytes).
#include <algorithm>
#include <climits>
#include <cstdint>

#include "daemon/lcm_messages.h"
#include "tests/fuzz/fuzz_support.h"

namespace {

void CheckStatusV4(const uint8_t* data, size_t size) {
  using namespace plumb::plumbd;
  auto decoded = DecodeStatusV4(data, static_cast<int>(size));
  if (!decoded.ok()) return;
  const plumb::status_v4_t& m = *decoded;
  const std::vector<uint8_t> again = Encode(m);
  PLUMB_FUZZ_CHECK(again.size() == size && std::equal(again.begin(), again.end(), data));
  const size_t n = static_cast<size_t>(m.num_cameras);
  PLUMB_FUZZ_CHECK(m.camera_ids.size() == n && m.frames.size() == n && m.drops.size() == n &&
                   m.observations.size() == n && m.coverage.size() == n &&
                   m.incomplete.size() == n && m.frame_rate_hz.size() == n &&
                   m.camera_state.size() == n && m.reopens.size() == n &&
                   m.lost_since_utime.size() == n);
  PLUMB_FUZZ_CHECK(m.warnings.size() == static_cast<size_t>(m.num_warnings));
  // One layout per fingerprint: what decodes as status_v4_t is no other status.
  PLUMB_FUZZ_CHECK(!DecodeAnyStatus(data, static_cast<int>(size)).ok());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > INT_MAX) return 0;
  using namespace plumb::plumbd;
  CheckStatusV4(data, size);
  auto received = DecodeAnyStatus(data, static_cast<int>(size));
  if (!received.ok()) return 0;
  const plumb::status_v2_t* m = &received->status;
  const std::vector<uint8_t> again = received->extended ? Encode(*m) : Encode(ToStatusV1(*m));
  PLUMB_FUZZ_CHECK(again.size() == size && std::equal(again.begin(), again.end(), data));
  const size_t n = static_cast<size_t>(m->num_cameras);
  PLUMB_FUZZ_CHECK(m->camera_ids.size() == n && m->frames.size() == n && m->drops.size() == n &&
                   m->observations.size() == n && m->coverage.size() == n &&
                   m->incomplete.size() == n && m->frame_rate_hz.size() == n &&
                   m->camera_state.size() == n);
  PLUMB_FUZZ_CHECK(m->warnings.size() == static_cast<size_t>(m->num_warnings));
  (void)StateName(m->state);
  return 0;
}
