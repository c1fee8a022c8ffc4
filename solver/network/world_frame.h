// SPDX-License-Identifier: Apache-2.0
// The world frame of a network calibration: origin at the fixed point of the first hanging, +Z
// against gravity, +X
// horizontal towards the centre of the first camera, +Y = Z x X (right-handed, metres). The
// geometric simulator (solver/simulation/room.h) uses the same convention.
//
// Gravity comes from the swing's dynamics when the instants carry timestamps: a straight string
// swinging about its fixed point (a simple or a compound pendulum, with linear damping) obeys
//   d x d'' = d x G - c (d x d'),   G = (m l / I) g,
// with d the unit string direction; this is linear in (G, c), whatever the amplitude, the shape
// of the swing or its asymmetry. It is solved by least squares over every run of three
// consecutive instants, robustly (pushes and glitches are trimmed). Without timestamps, or when
// the motion does not determine G, the vertical is the mean string direction (the equilibrium of
// a symmetric swing; biased by an asymmetric one).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "solver/network/network_bundle.h"
#include "solver/rigid3.h"
#include "solver/status.h"

namespace plumb {

struct WorldFrame {
  Rigid3d world_from_bundle;
  Eigen::Vector3d up_in_bundle{0, 0, 1};  // Unit vector against gravity, bundle frame.
  int origin_hanging = 0;                 // Index into BundleProblem::fixed_points.
  int x_camera = -1;                      // Camera that +X points to.
  int num_directions = 0;                 // Instants averaged for the vertical.
  bool from_dynamics = false;             // +Z from the swing's dynamics (see above).
  int num_dynamics_triples = 0;           // Instant triples of the dynamics fit (inliers).
  double dynamics_tilt_stddev_rad = 0.0;  // Standard deviation of its vertical's tilt.
  bool x_fallback = false;  // The camera is straight above/below the origin: +X follows its
                            // optical axis instead of its centre.
  // A free wand without any fixed hanging: the world frame is camera x_camera's own frame
  // (origin_hanging -1, up_in_bundle that camera's -Y, a guess).
  bool camera_frame = false;
  std::string description;  // For Calibration::world_frame.
};

// `first_camera` is the camera +X points to (normally rig camera 0; it must be active). Only the
// hangings with a fixed point define the frame; a dataset of a free wand alone gets the frame of
// `first_camera` (WorldFrame::camera_frame).
// `camera_names` (optional) name cameras in the description. FailedPrecondition when no
// instant or fixed point is observed.
StatusOr<WorldFrame> ComputeWorldFrame(const BundleProblem& problem, int first_camera,
                                       const std::vector<std::string>& camera_names = {});

// The vertical (+Z, against gravity) from the swing's dynamics, bundle frame. Uses the observed
// instants (`instant_seen`, or all when empty) with time_ns >= 0. FailedPrecondition when fewer
// than `min_triples` runs of three instants within `max_gap_s` exist or G is not determined.
struct SwingGravity {
  Eigen::Vector3d up{0, 0, 1};
  double tilt_stddev_rad = 0.0;
  double damping_per_s = 0.0;
  int num_triples = 0;  // Inliers.
};
StatusOr<SwingGravity> EstimateGravityFromSwing(const BundleProblem& problem,
                                                const std::vector<char>& instant_seen,
                                                int min_triples = 30, double max_gap_s = 0.1);

// Re-expresses every pose, fixed point and direction of `problem` in the frame `to_from_bundle`
// (taken by value: it may be one of the problem's own poses, which the call changes).
void TransformBundleProblem(Rigid3d to_from_bundle, BundleProblem* problem);

}  // namespace plumb
