// SPDX-License-Identifier: Apache-2.0
// libFuzzer target: calibration_t packets as `plumb ctl` and C++ subscribers receive them on
// PLUMB_CALIBRATION (safe decoding, conversion to the solver's Calibration).
#include <algorithm>
#include <climits>
#include <cstdint>

#include "daemon/lcm_messages.h"
#include "tests/fuzz/fuzz_support.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  if (size > INT_MAX) return 0;
  using namespace plumb::plumbd;
  auto m = DecodeCalibration(data, static_cast<int>(size));
  if (!m.ok()) return 0;
  const std::vector<uint8_t> again = Encode(*m);
  PLUMB_FUZZ_CHECK(again.size() == size && std::equal(again.begin(), again.end(), data));
  const plumb::Calibration c = FromLcm(*m);
  PLUMB_FUZZ_CHECK(c.cameras.size() == static_cast<size_t>(m->num_cameras));
  PLUMB_FUZZ_CHECK(c.fixed_points_world.size() == static_cast<size_t>(m->num_fixed_points));
  return 0;
}
