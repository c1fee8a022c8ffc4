// SPDX-License-Identifier: Apache-2.0
// The world frame of a network calibration: origin at the fixed point of the first hanging, +Z
// against gravity (the swing's equilibrium direction, taken as the mean string direction), +X
// horizontal towards the centre of the first camera, +Y = Z x X (right-handed, metres). The
// geometric simulator (solver/simulation/room.h) uses the same convention.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "solver/network_bundle.h"
#include "solver/rigid3.h"
#include "solver/status.h"

namespace plumb {

struct WorldFrame {
  Rigid3d world_from_bundle;
  Eigen::Vector3d up_in_bundle{0, 0, 1};  // Unit vector against gravity, bundle frame.
  int origin_hanging = 0;                 // Index into BundleProblem::fixed_points.
  int x_camera = -1;                      // Camera that +X points to.
  int num_directions = 0;                 // Instants averaged for the vertical.
  bool x_fallback = false;  // The camera is straight above/below the origin: +X follows its
                            // optical axis instead of its centre.
  std::string description;  // For Calibration::world_frame.
};

// `first_camera` is the camera +X points to (normally rig camera 0; it must be active).
// `camera_names` (optional) name cameras in the description. FailedPrecondition when no
// instant or fixed point is observed.
StatusOr<WorldFrame> ComputeWorldFrame(const BundleProblem& problem, int first_camera,
                                       const std::vector<std::string>& camera_names = {});

// Re-expresses every pose, fixed point and direction of `problem` in the frame `to_from_bundle`.
void TransformBundleProblem(Rigid3d to_from_bundle, BundleProblem* problem);

}  // namespace plumb
