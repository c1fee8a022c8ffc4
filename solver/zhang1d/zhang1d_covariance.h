// SPDX-License-Identifier: Apache-2.0
// The covariance of the 1D calibration (step 6 of the pipeline): the Fisher
// information of the free camera parameters and fixed points, the direction of
// every instant eliminated through the Schur complement of its 2x2 block,
// inverted with Jacobi scaling (solver/math/ information.h). At the truth and
// the true noise it is the Cramer-Rao bound; its reciprocal condition number is
// the degeneracy verdict's measure. Thread-compatible: a pure function.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "solver/intrinsics_covariance.h"
#include "solver/status.h"
#include "solver/zhang1d/zhang1d_problem.h"

namespace plumb {

// The covariance of a 1D calibration, the directions eliminated.
struct Zhang1dCovariance {
  IntrinsicsCovariance camera;                          // Intrinsics and distortion.
  std::vector<Eigen::Matrix3d> fixed_point_covariance;  // Per hanging, m^2.
  double reciprocal_condition = 0.0;  // Of the Jacobi-scaled reduced information matrix.
  int num_residuals = 0;              // Scalar residuals.
  int num_parameters = 0;             // Free parameters (global + 2 per direction).
};

struct ReducedCovarianceOptions {
  Zhang1dParameterization parameterization;  // The free parameters.
  double sigma_px = 1.0;                     // Isotropic pixel noise per coordinate (>= 0).

  Status Check() const;
};

// The covariance at `state` of the observations `problem` takes with `use` (and
// their beads marked in `inlier`, when non-empty: per observation and bead).
// InvalidArgument when the state does not match the observations;
// FailedPrecondition when a bead is behind the camera, a parameter has no
// information or the reduced information matrix is singular.
StatusOr<Zhang1dCovariance> ComputeReducedCovariance(
    const Zhang1dInput& input, const Zhang1dProblem& problem, const Zhang1dState& state,
    const ReducedCovarianceOptions& options, const std::vector<bool>& use = {},
    const std::vector<std::vector<bool>>& inlier = {});

}  // namespace plumb
