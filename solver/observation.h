// SPDX-License-Identifier: Apache-2.0
// What the bead tracker reports for one frame of one camera: the beads it found and identified.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

namespace plumb {

struct DetectedBead {
  int bead = -1;             // Index along the string (0 = nearest the fixed point); -1 unknown.
  Eigen::Vector2d uv{0, 0};  // Pixel position, OpenCV convention (centre of top-left pixel = 0,0).
  double sigma_px = 0.0;     // Estimated standard deviation of each coordinate, pixels.
  float quality = 0.0f;      // 0..1, detector confidence (contrast, roundness, fit).
};

struct BeadObservation {
  std::string camera_id;
  uint64_t frame_sequence = 0;
  int64_t timestamp_ns = -1;  // Host CLOCK_REALTIME of the exposure, ns.
  std::vector<DetectedBead> beads;
};

}  // namespace plumb
