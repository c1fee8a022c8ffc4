// SPDX-License-Identifier: Apache-2.0
// Construction and lookup helpers of Calibration.
#include "solver/calibration.h"

#include <chrono>

namespace plumb {

Calibration NewCalibration(const std::string& id_prefix) {
  Calibration calib;
  calib.created_unix_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                              std::chrono::system_clock::now().time_since_epoch())
                              .count();
  calib.calibration_id = id_prefix + "-" + std::to_string(calib.created_unix_ns);
  return calib;
}

int Calibration::FindCamera(const std::string& id) const {
  for (size_t i = 0; i < cameras.size(); ++i) {
    if (cameras[i].camera.id == id) return static_cast<int>(i);
  }
  return -1;
}

}  // namespace plumb
