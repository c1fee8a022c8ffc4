// SPDX-License-Identifier: Apache-2.0
// Calls into each installed plumb library, so that linking against the exported targets is
// tested too; prints one line per library.
#include <cstdio>

#include "capture/frame_source.h"
#include "daemon/lcm_messages.h"
#include "plumb/status_v2_t.hpp"
#include "solver/calibrate.h"

int main() {
  // An empty dataset is refused with a message (the solver links, Ceres included).
  const plumb::StatusOr<plumb::Calibration> c = plumb::Calibrate(plumb::Dataset{});
  std::printf("solver: Calibrate(empty) -> %s\n", c.status().ToString().c_str());
  std::printf("capture: %zu backends:", plumb::BackendRegistry::Global().Names().size());
  for (const std::string& name : plumb::BackendRegistry::Global().Names()) {
    std::printf(" %s", name.c_str());
  }
  std::printf("\n");
  std::printf("daemon: status_v2_t goes to %s\n",
              plumb::plumbd::VersionedChannel("PLUMB_STATUS", 2).c_str());
  std::printf("proto: status_v2_t fingerprint %llx\n",
              static_cast<unsigned long long>(plumb::status_v2_t::getHash()));
  return c.ok() || plumb::BackendRegistry::Global().Names().empty() ? 1 : 0;
}
