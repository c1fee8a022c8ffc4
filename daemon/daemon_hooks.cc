// SPDX-License-Identifier: Apache-2.0
// The default solve and file writers of plumbd.
#include "daemon/daemon.h"

namespace plumb::plumbd {

DaemonHooks DefaultHooks() {
  DaemonHooks hooks;
  // Wired to Calibrate() and the CALIB.json/export writers once solver/calibrate.h lands.
  hooks.solve = [](const Dataset&, const SolverConfig&) -> StatusOr<Calibration> {
    return Unimplemented("this build has no calibration solver yet (solver/calibrate.h)");
  };
  return hooks;
}

}  // namespace plumb::plumbd
