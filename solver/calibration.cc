// SPDX-License-Identifier: Apache-2.0
// Lookup helpers of Calibration.
#include "solver/calibration.h"

namespace plumb {

int Calibration::FindCamera(const std::string& id) const {
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i].camera.id == id) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace plumb
