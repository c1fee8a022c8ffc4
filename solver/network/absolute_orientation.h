// SPDX-License-Identifier: Apache-2.0
// Absolute orientation: the rigid (or similarity) transform that best maps one set of 3D points
// onto corresponding points, in closed form (Horn 1987, Umeyama 1991).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "solver/rigid3.h"
#include "solver/status.h"

namespace plumb {

struct AbsoluteOrientationOptions {
  // Also estimate a scale s (b = s R a + t). Off for metric reconstructions, where the scale is
  // known (bead spacing): then only the rotation and the translation are estimated.
  bool estimate_scale = false;
  // Refuse point sets whose spread is (numerically) one-dimensional: the second singular value
  // of the centred cross-covariance, relative to the first, must exceed this.
  double min_relative_singular_value = 1e-9;

  Status Check() const;
};

struct AbsoluteOrientation {
  Rigid3d b_from_a;    // x_b = scale * (rotation * x_a) + translation.
  double scale = 1.0;  // 1 unless AbsoluteOrientationOptions::estimate_scale.
  double rms = 0.0;    // Weighted RMS distance |b - T(a)| of the fit, in the points' unit.
  int num_points = 0;
};

// Minimises sum_i w_i |b_i - (s R a_i + t)|^2 over R in SO(3), t (and s). `weights` may be
// empty (all 1); otherwise one non-negative weight per point. Needs at least three points that
// do not lie on one line; returns FailedPrecondition (naming the reason) otherwise and
// InvalidArgument for mismatched or non-finite input.
StatusOr<AbsoluteOrientation> EstimateAbsoluteOrientation(
    const std::vector<Eigen::Vector3d>& points_a, const std::vector<Eigen::Vector3d>& points_b,
    const std::vector<double>& weights = {},
    const AbsoluteOrientationOptions& options = AbsoluteOrientationOptions());

}  // namespace plumb
