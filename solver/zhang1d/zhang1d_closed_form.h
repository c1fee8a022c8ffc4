// SPDX-License-Identifier: Apache-2.0
// The closed form of the 1D calibration (Zhang (2004), §2.5.3, eqs.
// (2.37)-(2.45)), generalized to any number of beads and hangings: per instant
// the 1D projective map from bead distance to image point gives h = A n / z_A
// (every moving bead contributes); the stacked constraints v(h)^T x = 1 with x
// = z_A^2 [B11 B12 B22 B13 B23 B33] (2.43-2.45) give the image of the absolute
// conic B = A^-T A^-1, from which A, z_A, the fixed points and the directions
// follow. Thread-compatible: pure functions.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "solver/camera_model.h"
#include "solver/ids.h"
#include "solver/status.h"
#include "solver/zhang1d/zhang1d_problem.h"

namespace plumb {

// The image of the absolute conic B = A^-T A^-1 of intrinsics A (2.40-2.41).
Eigen::Matrix3d AbsoluteConic(const CameraIntrinsics& intrinsics);

// Extracts A and z_A from x = z_A^2 [B11 B12 B22 B13 B23 B33] (2.45 and the
// extraction after it, with the squares Zhang's printed formulas (2004, §2.5.4)
// lose). FailedPrecondition, naming the quantity, when x is not z^2 times a
// positive-definite conic (a root of a negative number).
StatusOr<CameraIntrinsics> IntrinsicsFromConicVector(const Eigen::Matrix<double, 6, 1>& x,
                                                     double* z_fixed_point);

// Per instant i, h = A n / z_A scaled by the distance unit: the 1D projective
// map m(d) = (a + d h_12) / (1 + d h_3) through the fixed-point image a (pixels
// or normalized coordinates, as `to_frame` maps them) fitted to every moving
// bead, reweighted once so that every bead counts as its pixel error. Distances
// are divided by `distance_unit`. False when the beads do not determine h.
bool FitDirectionImage(const Zhang1dInput& input, const Zhang1dProblem& problem, size_t i,
                       const Eigen::Matrix3d& to_frame, const Eigen::Vector2d& a_frame,
                       double distance_unit, Eigen::Vector3d* h);

struct ClosedFormOptions {
  // Hartley normalization of the image coordinates (and of the bead distances)
  // before the linear solve; off only to compare with Zhang's unnormalized
  // equations (2004, eqs. (2.43)-(2.45)).
  bool normalize = true;

  Status Check() const { return Status::Ok(); }  // Every value is valid.
};

struct ClosedFormResult {
  Zhang1dState state;                         // Directions of the skipped observations are zero.
  std::array<double, 6> v_singular_values{};  // Of the (normalized) V of (2.44), / the largest.
  int num_instants = 0;                       // Instants in the linear system.
  std::string message;                        // A one-line summary.
};

// The closed form for given fixed-point images (one per hanging of `problem`).
// Observations with fewer than two moving beads, or not marked in `use` (when
// non-empty), are skipped. FailedPrecondition when fewer than 6 instants give a
// projective map or the recovered conic is not real.
StatusOr<ClosedFormResult> SolveClosedForm(const Zhang1dInput& input, const Zhang1dProblem& problem,
                                           const std::vector<Eigen::Vector2d>& fixed_point_images,
                                           const std::vector<bool>& use,
                                           const ClosedFormOptions& options = {});

}  // namespace plumb
