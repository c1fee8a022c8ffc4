// SPDX-License-Identifier: Apache-2.0
// The maximum-likelihood refinement of the 1D calibration (Zhang (2004),
// §2.5.4, eq. (2.46)): Levenberg-Marquardt in Ceres over the free intrinsics
// (optionally distortion), the fixed points and one unit direction per instant
// (ceres::SphereManifold<3>), the directions eliminated by the Schur
// complement. Around the solve, an explicit loop of named stages:
//
//   1. Solve          Levenberg-Marquardt with the user's loss (or the Cauchy
//   loss of the
//                     screening solve);
//   2. Re-search      every direction again for the refined camera (one caught
//   in the
//                     mirror-image minimum is found) and solve again when one
//                     got better;
//   3. Screen         estimate the noise from the residuals, and then either
//                       - stop (no bead beyond the outlier threshold, or no
//                       rounds left),
//                       - solve once with a Cauchy loss (the first outliers
//                       without a robust
//                         loss of the user's: a gross outlier masks itself by
//                         pulling its instant's direction),
//                       - call it a misfit (too many beads beyond the
//                       threshold: every bead
//                         back, one last solve), or
//                       - remove the outliers and solve again.
//
// Thread-compatible: Ceres runs on `num_threads` threads inside one call.
#pragma once

#include <limits>
#include <string>
#include <vector>

#include "solver/math/robust_loss.h"
#include "solver/status.h"
#include "solver/zhang1d/zhang1d_directions.h"
#include "solver/zhang1d/zhang1d_problem.h"

namespace plumb {

// Floor of the outlier threshold (pixels), so that noiseless data keep every
// bead.
constexpr double kZhang1dMinOutlierThresholdPx = 1e-2;

// How the refinement solves and screens: the robust loss, outlier removal and Ceres' limits.
// Zhang1dOptions (the calibration's options, zhang1d.h) carries the same settings by deriving
// from this struct, and hands them on unchanged.
struct RefinementSolverOptions {
  RobustLoss loss = RobustLoss::kNone;
  double loss_scale_px = 2.0;  // Threshold of the robust loss, pixels (> 0).
  // Beads whose residual exceeds this many estimated noise sigmas are removed
  // and the problem solved again (<= 0 keeps every bead).
  double outlier_threshold_sigmas = 5.0;
  int max_outlier_rounds = 3;
  // More beads beyond the threshold than this fraction is a misfit of the
  // model: then no bead is removed (the result says so).
  double max_outlier_fraction = 0.1;
  int max_iterations = 100;
  double function_tolerance = 1e-12;
  double gradient_tolerance = 1e-14;
  double parameter_tolerance = 1e-12;
  int num_threads = 1;

  Status Check() const;
};

struct RefinementOptions : RefinementSolverOptions {
  Zhang1dParameterization parameterization;
  // Stage 2 (off: the directions of the solve are kept).
  bool search_directions = true;
  DirectionSearchOptions direction_search;  // Its min_relative_improvement is not used.

  Status Check() const;
};

struct RefinementSummary {
  bool success = false;  // A usable solution (possibly of an earlier solve, see message).
  int iterations = 0;    // Ceres iterations of every solve.
  int num_solves = 0;
  double initial_cost = 0.0;  // Ceres cost (0.5 sum r^2, px^2) at the start.
  double final_cost = 0.0;    // Of the last usable solve.
  std::string message;        // "converged", or why the last solve failed.
};

struct RefinementResult {
  Zhang1dState state;
  std::vector<std::vector<bool>> inlier;  // Per observation, per bead.
  int num_outliers = 0;
  int num_observations = 0;  // Inlier beads of the observations taken.
  double outlier_threshold_px = std::numeric_limits<double>::infinity();
  bool misfit = false;  // More beads beyond the threshold than outliers can explain.
  double misfit_fraction = 0.0;
  RefinementSummary summary;
};

// Refines `start` over the observations `problem` takes with `use`. The options
// are valid.
RefinementResult Refine(const Zhang1dInput& input, const Zhang1dProblem& problem,
                        const std::vector<bool>& use, const Zhang1dState& start,
                        const RefinementOptions& options);

}  // namespace plumb
