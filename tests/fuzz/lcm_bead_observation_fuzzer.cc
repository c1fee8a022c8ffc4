// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: bead_observation_t packets as plumbd receives them on PLUMB_OBSERVATIONS
// (safe decoding, validation against a string of 8 beads and of any length, conversion).
#include <algorithm>
#include <climits>
#include <cstdint>

#include "daemon/lcm_messages.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > INT_MAX) return 0;
  using namespace plumb::plumbd;
  auto m = DecodeBeadObservation(data, static_cast<int>(size));
  if (!m.ok()) return 0;
  // An accepted packet is exactly one message: encoding it again gives the same bytes.
  const std::vector<uint8_t> again = Encode(*m);
  PLUMB_FUZZ_CHECK(again.size() == size && std::equal(again.begin(), again.end(), data));
  const size_t n = static_cast<size_t>(m->num_beads);
  PLUMB_FUZZ_CHECK(m->bead_index.size() == n && m->u.size() == n && m->v.size() == n &&
                   m->sigma_px.size() == n && m->quality.size() == n);
  for (int num_string_beads : {0, 8}) {
    if (!CheckObservation(*m, num_string_beads).ok()) continue;
    const plumb::BeadObservation o = ToBeadObservation(*m);
    PLUMB_FUZZ_CHECK(o.beads.size() == n && o.camera_id == m->camera_id);
  }
  return 0;
}
