// SPDX-License-Identifier: Apache-2.0
// Steps 3-5 of the 1D pipeline: the refinement (zhang1d_refinement.h) from the closed form and,
// when that is not real or its result explains the beads worse than their collinearity says it
// should, from fallback starts over a range of focal lengths (square pixels, the principal
// point at the image centre, each fixed point at the median depth the conic constraint gives
// its instants). Starts are ranked by plausibility (intrinsics no camera has mean the optimizer
// followed a degenerate valley), then by a robust score at one truncation for all.
// Thread-compatible: pure functions.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "solver/status.h"
#include "solver/zhang1d/zhang1d_problem.h"
#include "solver/zhang1d/zhang1d_refinement.h"

namespace plumb {

// A camera any real lens is within a factor of a few of: square pixels, the principal point at
// the image centre (or the centroid of the beads), focal length the image diagonal.
struct NominalCamera {
  Eigen::Vector2d centre = Eigen::Vector2d::Zero();
  double diagonal = 1.0;
  bool from_image_size = false;
};
NominalCamera MakeNominalCamera(const Zhang1dInput& input);

// Singular values of the 3xN matrix whose scatter is given, divided by the largest.
Eigen::Vector3d DirectionSpread(const Eigen::Matrix3d& scatter);

// Spread of the string directions that the images alone show: the projective map of each
// instant gives h = K n / z, and K^-1 of the nominal camera maps the h back to directions that
// are wrong by an affine map but keep its rank: a planar swing stays planar, one direction one.
Eigen::Vector3d NominalDirectionSpread(const Zhang1dInput& input, const Zhang1dProblem& problem,
                                       const std::vector<bool>& use,
                                       const std::vector<Eigen::Vector2d>& fixed_point_images,
                                       const NominalCamera& nominal);

// The noise of a refinement's ML fit, dof-corrected for `num_parameters` free parameters (NaN
// without redundancy).
double FitSigma(const RefinementResult& fit, int num_parameters);

struct StartsOptions {
  RefinementOptions refinement;
  bool closed_form_start = true;  // Off: the fallback starts only (tests, measurements).
  // Search the directions of the closed form's start before refining it (the fallback starts,
  // which have none, are always searched).
  bool search_directions = true;
  int num_fallback_starts = 8;
  // Fallback starts are tried when the refined noise exceeds this multiple of the collinearity
  // noise (>= 1).
  double restart_noise_ratio = 1.15;

  Status Check() const;
};

// What the starts are made from: the outcome of steps 1 and 2.
struct StartsInput {
  const std::vector<bool>& used;                           // Per observation.
  const std::vector<Eigen::Vector2d>& fixed_point_images;  // Per hanging, pixels.
  double collinearity_sigma_px = 0.0;
  double robust_collinearity_sigma_px = 0.0;
  const Zhang1dState* closed_form = nullptr;  // Null when the closed form is not real.
  NominalCamera nominal;
};

struct StartsSummary {
  int num_starts = 0;        // Starts refined.
  std::string last_failure;  // Why the last start that failed did.
};

struct StartsResult {
  RefinementResult best;  // best.summary.success: some start converged.
  bool plausible = false;
  std::string implausible_reason;  // Why the best (implausible) solution is not plausible.
  StartsSummary summary;
};

StartsResult RefineFromStarts(const Zhang1dInput& input, const Zhang1dProblem& problem,
                              const StartsInput& starts, const StartsOptions& options);

}  // namespace plumb
