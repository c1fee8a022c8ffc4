// SPDX-License-Identifier: Apache-2.0
// The simulation of 1D calibration of Zhang (2004), §2.5.7, with its ground truth: a camera, a
// fixed point and random string directions, projected with Gaussian pixel noise. Used by the
// zhang1d tests and benchmark as the first yardstick of the estimator.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "solver/camera_model.h"
#include "solver/math/constants.h"
#include "solver/zhang1d/zhang1d.h"

namespace plumb {

struct Zhang2004SceneOptions {
  // Zhang's camera: alpha = beta = 1000, gamma = 0, u0 = 320, v0 = 240, 640x480.
  CameraIntrinsics camera = [] {
    CameraIntrinsics c;
    c.fx = 1000.0;
    c.fy = 1000.0;
    c.cx = 320.0;
    c.cy = 240.0;
    return c;
  }();
  int width = 640;
  int height = 480;
  Eigen::Vector3d fixed_point_in_cam{0.0, 0.35, 1.5};  // Metres (Zhang's [0, 35, 150] cm).
  // A, C (midpoint) and B of Zhang's 70 cm stick; the fixed point is visible when the first
  // distance is 0.
  std::vector<double> bead_distances_m{0.0, 0.35, 0.70};
  int num_instants = 100;
  // Direction = (sin t cos p, sin t sin p, cos t), t uniform in [theta_min, theta_max], p uniform
  // in [phi_min, phi_max] (Zhang: [pi/6, 5pi/6] x [pi, 2pi]). phi_min = phi_max gives a
  // swing in one plane.
  double theta_min = kPi / 6.0;
  double theta_max = 5.0 * kPi / 6.0;
  double phi_min = kPi;
  double phi_max = 2.0 * kPi;
  double noise_px = 0.0;  // Standard deviation of the Gaussian noise on each coordinate.
};

struct Zhang2004Scene {
  Zhang1dInput input;  // One hanging (0), instants 0..num_instants-1, every bead seen.
  Zhang1dState truth;  // Camera, fixed point and directions that generated it.
  std::vector<HangingId> hangings{HangingId(0)};
};

// Deterministic for a given seed (std::mt19937_64).
Zhang2004Scene SimulateZhang2004Scene(const Zhang2004SceneOptions& options, uint64_t seed);

}  // namespace plumb
