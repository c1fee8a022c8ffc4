// SPDX-License-Identifier: Apache-2.0
// The string direction of each instant for a given camera and fixed point (step
// 3 of the 1D pipeline): the direction that best explains the instant's beads,
// found by a 1D search over the circle of directions in the plane through the
// camera centre, the fixed point and the ray of the farthest bead (every such
// direction puts that bead on its ray), polished by golden-section steps; and,
// for instants a gross outlier has pulled, a direction through one of their
// beads. The refinement then moves every direction by Gauss-Newton on the
// sphere. Thread-compatible: pure functions of their arguments.
#pragma once

#include <vector>

#include "solver/status.h"
#include "solver/zhang1d/zhang1d_problem.h"

namespace plumb {

struct DirectionSearchOptions {
  // Samples of the circle per instant (>= 8).
  int samples = 48;
  // A direction is replaced only when the new one lowers its instant's cost by
  // more than this fraction of it (0: any clear improvement).
  double min_relative_improvement = 0.0;

  Status Check() const;
};

struct DirectionSearchSummary {
  int num_failed = 0;   // Instants for which no direction keeps every bead in front.
  int num_changed = 0;  // Directions replaced by a better one.
};

// For every observation that `problem` takes with `use`, replaces the direction
// of `state` by the best of the circle when it is better. `inlier` (optional,
// per observation and bead) masks beads. The options are valid.
DirectionSearchSummary SearchDirections(const Zhang1dInput& input, const Zhang1dProblem& problem,
                                        const std::vector<bool>& use,
                                        const DirectionSearchOptions& options, Zhang1dState* state,
                                        const std::vector<std::vector<bool>>* inlier = nullptr);

// For each observation marked in `instants`, the direction that puts the most
// of its inlier beads within `threshold_px` (then the smallest truncated cost):
// the current one, or one through a single bead (the two points of its ray at
// its distance from the fixed point).
void RehypothesizeDirections(const Zhang1dInput& input, const Zhang1dProblem& problem,
                             const std::vector<bool>& instants, double threshold_px,
                             const std::vector<std::vector<bool>>& inlier, Zhang1dState* state);

}  // namespace plumb
