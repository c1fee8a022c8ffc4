// SPDX-License-Identifier: Apache-2.0
// Initial values for the network bundle from a free-moving wand (RIG.yaml `string.motion: free`),
// where no camera can be calibrated alone (chapter 2.5.1): the beads seen by two cameras at one
// instant are point correspondences. Stages:
//   1. CheckWandCollinearity: views (camera, instant) whose beads are not on an image line are
//      left out (counted; refused when systematic).
//   2. GuessFocalLength: one focal length for every camera, the one whose two-view
//      reconstruction of the strongest camera pair gives the wand the most constant length;
//      then each camera's own when its strongest pair fits the wand's length clearly worse
//      (RefineFocalPerCamera: a room may mix wide and narrow lenses), the same criterion on that
//      pair with the partner's guess held.
//   3. RelativePoses: per camera pair with enough shared instants, the essential matrix of the
//      normalized beads (OpenCV's 5-point solver in RANSAC), its pose, and the metric scale from
//      the bead distances.
//   4. Chain the poses over a maximum spanning tree of the pairs (weight: inlier beads).
//   5. Triangulate every instant from the posed cameras and fit the wand (origin, direction) or,
//      for a hanging with a fixed point, its fixed point.
// The result is a NetworkInitResult (as the 1D initialization gives) in the root camera's frame.
#pragma once

#include <functional>
#include <string>

#include "solver/dataset.h"
#include "solver/network/network_failure.h"
#include "solver/network/network_init.h"
#include "solver/status.h"

namespace plumb {

struct WandInitOptions {
  // A camera pair is linked when it shares at least this many instants with two or more beads
  // seen by both.
  int min_shared_instants = 15;
  // At most this many shared instants per pair are used for its essential matrix (evenly spread).
  int max_pair_instants = 400;
  // RANSAC threshold of the essential matrix, pixels (at the focal length guess).
  double ransac_threshold_px = 2.0;
  // Focal length search of stage 2, in units of the larger image side: a geometric grid of
  // `focal_steps` values in [min, max], then a golden-section refinement.
  double min_focal_factor = 0.3;
  double max_focal_factor = 4.0;
  int focal_steps = 24;
  // Stage 2b, each camera's own focal length: `per_camera_focal_rounds` passes (0 = one shared
  // focal length) over the cameras whose strongest pair fits the wand's length clearly worse
  // than the strongest pair of all; each searched within [1/range, range] x its guess over
  // `per_camera_focal_steps` values, then refined, on `per_camera_focal_instants` instants.
  int per_camera_focal_rounds = 1;
  double per_camera_focal_range = 4.0;
  int per_camera_focal_steps = 7;
  int per_camera_focal_instants = 50;
  // Stage 1: a bead farther than max(min_px, ratio x min(the camera's median such distance,
  // max_median_px)) from its view's line marks the view as not collinear (the cap: beads off
  // the line in every view must not raise their own limit); a camera with more than
  // max_noncollinear_fraction of its views so marked is refused.
  double collinearity_min_px = 2.0;
  double collinearity_ratio = 6.0;
  double collinearity_max_median_px = 1.5;
  double max_noncollinear_fraction = 0.3;
  std::function<void(const std::string&)> progress;

  Status Check() const;
};

// FailedPrecondition (kNoCameraStarted) naming the cameras that are not linked when fewer than
// two cameras can be posed; InvalidArgument naming the camera when its beads are systematically
// not collinear. Cameras outside the root's component are left inactive (CameraInit::message
// says why). Wand instants seen by fewer than two posed cameras are dropped from the problem
// (one view of a wand determines it exactly and tells nothing about the camera).
NetworkStatusOr<NetworkInitResult> InitializeWandNetwork(const Dataset& dataset,
                                                         const WandInitOptions& options);

}  // namespace plumb
