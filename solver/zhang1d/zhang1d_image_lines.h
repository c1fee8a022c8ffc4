// SPDX-License-Identifier: Apache-2.0
// Step 1 of the 1D pipeline: an image line per instant through its moving beads, the
// fixed-point image of every hanging from those lines (and the fixed bead when it is visible;
// solver/zhang1d/fixed_point.h, Zhang (2004), §2.5.6, eqs. (2.47)/(2.48)), and the noise that the
// collinearity of the beads shows before any camera is known: the yardstick of the later stages.
// Thread-compatible: a pure function.
#pragma once

#include <Eigen/Core>
#include <limits>
#include <string>
#include <vector>

#include "solver/zhang1d/fixed_point.h"
#include "solver/zhang1d/zhang1d_problem.h"

namespace plumb {

struct ImageLinesSummary {
  bool success = false;
  std::string message;  // Why the camera cannot be calibrated (too few instants, no fixed point).
};

struct ImageLinesResult {
  std::vector<Eigen::Vector2d> fixed_point_images;  // Per hanging, pixels.
  std::vector<bool> used;                           // Per observation: usable, with a line.
  std::vector<bool> closed_form_use;  // Per observation: used, and its line meets the fixed point.
  int num_used = 0;
  int num_closed_form = 0;
  // Noise of the bead positions from the line fits and the fixed-point fits (0 when not
  // computed, NaN without redundancy).
  double collinearity_sigma_px = 0.0;
  // The same robust to a few wrong beads: the median over instants of the line-fit variance of
  // all their beads, scaled by the median of chi^2_nu / nu (NaN with fewer than 6 instants of 3
  // or more beads).
  double robust_collinearity_sigma_px = 0.0;
  // How far below sigma the robust estimate may plausibly fall: its ratio to sigma at
  // kMisfitSigmas standard errors of the sample median below the median (NaN when not
  // computed).
  double robust_sigma_low_ratio = std::numeric_limits<double>::quiet_NaN();
  ImageLinesSummary summary;
};

// Standard errors of the sample median that the robust noise may lie below sigma.
constexpr double kZhang1dMisfitSigmas = 4.0;

ImageLinesResult FitImageLines(const Zhang1dInput& input, const Zhang1dProblem& problem,
                               const FixedPointOptions& options);

}  // namespace plumb
