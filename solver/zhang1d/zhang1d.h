// SPDX-License-Identifier: Apache-2.0
// Single-camera calibration from a 1D object moving about a fixed point: Z. Zhang,
// "Camera Calibration", in G. Medioni and S. B. Kang (eds.), Emerging Topics in Computer Vision,
// Prentice Hall, 2004, §2.5 ("Zhang (2004)" in the comments of plumb; equation numbers are its):
// the closed form (2.37-2.45) generalized to any number of beads, the maximum-likelihood
// refinement (2.46) in Ceres, the covariance of the intrinsics and the detection of degenerate
// motion.
//
// Frames and units: everything is in the camera frame (the single-camera world frame), metres
// and pixels (OpenCV convention). Bead k of instant i is at
//   fixed_point_in_cam[hanging(i)] + d_k * direction_in_cam[i],  |direction| = 1.
//
// The pipeline of CalibrateZhang1d, per camera, one stage per file (each with its options and
// summary):
//   1. FitImageLines (zhang1d_image_lines.h): an image line per instant (moving beads), the
//      fixed-point image of every hanging (fixed_point.h: 2.47 hidden, 2.48 visible) and the
//      collinearity noise;
//   2. SolveClosedForm (zhang1d_closed_form.h): per instant the 1D projective map from bead
//      distance to image point gives h = A n / z_A (every bead contributes); the stacked
//      constraints v(h)^T x = 1 with x = z_A^2 [B11 B12 B22 B13 B23 B33] (2.43-2.45) give the
//      image of the absolute conic B = A^-T A^-1, from which A and z_A follow;
//   3. SearchDirections (zhang1d_directions.h): per instant the direction that best explains
//      its beads for that camera and fixed point (a 1D search in the plane of the image line);
//   4. Refine (zhang1d_refinement.h): Levenberg-Marquardt over intrinsics (optionally
//      distortion), fixed points and one unit direction per instant (ceres::SphereManifold<3>),
//      the directions eliminated by the Schur complement, in a loop of solve, direction
//      re-search and outlier screening;
//   5. RefineFromStarts (zhang1d_starts.h): when the closed form is not real, or the result
//      explains the beads worse than their collinearity says it should, further starts from a
//      range of focal lengths;
//   6. ComputeReducedCovariance (zhang1d_covariance.h) from the Schur-reduced normal equations,
//      and the degeneracy verdict from their conditioning;
// and, with Zhang1dOptions::select_distortion, the whole of it per nested distortion model,
// SelectDistortion (solver/distortion_selection.h) choosing among them.
// Thread-compatible: no shared state; Ceres runs on `num_threads` threads.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "solver/camera_model.h"
#include "solver/distortion_selection.h"
#include "solver/ids.h"
#include "solver/math/robust_loss.h"
#include "solver/status.h"
#include "solver/zhang1d/fixed_point.h"
#include "solver/zhang1d/zhang1d_closed_form.h"
#include "solver/zhang1d/zhang1d_covariance.h"
#include "solver/zhang1d/zhang1d_problem.h"
#include "solver/zhang1d/zhang1d_refinement.h"
#include "solver/zhang1d/zhang1d_starts.h"

namespace plumb {

struct Zhang1dOptions : RefinementSolverOptions {
  FixedPointOptions fixed_point;

  // --- Closed form.
  // Hartley normalization of the image coordinates (and of the bead distances) before the
  // linear solve; off only to compare with Zhang's unnormalized equations (2004, eqs.
  // (2.43)-(2.45)).
  bool normalize = true;

  // --- Refinement (2.46).
  bool refine = true;
  bool fix_skew = false;          // Hold skew at 0.
  bool fix_aspect_ratio = false;  // Hold fy = aspect_ratio * fx.
  double aspect_ratio = 1.0;      // Used when fix_aspect_ratio (> 0).
  // Which OpenCV distortion coefficients (k1 k2 p1 p2 k3) are estimated; the others stay 0.
  // 1D calibration constrains distortion weakly: estimate only what the lens needs.
  std::array<bool, kNumDistortionParams> estimate_distortion{};
  // Off: estimate exactly the coefficients of `estimate_distortion`. On: take them as the largest
  // model and estimate the smallest of the nested models none < k1 < k1 k2 < k1 k2 p1 p2 < all
  // five (those within the largest, and the largest itself) whose fit no larger calibrated model
  // beats by a likelihood-ratio test at `distortion_test_level` (chi-square of the cost
  // difference on the largest model's inlier beads, in units of its noise variance;
  // solver/distortion_selection.h, shared with the target-based paths). The chosen model and
  // the test are in the result.
  bool select_distortion = false;
  double distortion_test_level = 1e-3;  // In (0, 1): false-selection probability per test.
  // The robust loss, outlier removal (more beads beyond the threshold than
  // max_outlier_fraction means the model does not fit, e.g. an unmodelled lens distortion: then
  // no bead is removed and the result carries a warning) and Ceres' limits: the fields of
  // RefinementSolverOptions (zhang1d_refinement.h), which this struct derives from.

  // --- Initialization.
  // Further starts from focal lengths spread over [0.3, 5] x the image diagonal (principal
  // point at the image centre), tried when the closed form is not real or when the refined
  // noise exceeds `restart_noise_ratio` x the noise that the collinearity of the beads shows.
  int num_fallback_starts = 8;
  double restart_noise_ratio = 1.15;
  // Search each instant's direction over the circle of directions that put its beads on their
  // image line (step 3), before the refinement and again after it (a direction caught in the
  // mirror-image minimum is found and the problem solved again). Off: the closed form's
  // directions are used as they are (Zhang's procedure, 2004, §2.5.5; for measurements).
  bool search_directions = true;
  // Samples of the 1D direction search per instant (>= 8).
  int direction_search_samples = 48;
  // Refine from the closed form (off: from the fallback starts only; for tests and measurements).
  bool closed_form_start = true;

  // --- Degeneracy.
  // Smallest accepted reciprocal condition number of the Jacobi-scaled Schur-reduced
  // information matrix of the intrinsics and fixed points.
  double min_reciprocal_condition = 1e-10;
  // Largest accepted standard deviation of fx and fy relative to their value.
  double max_relative_focal_stddev = 0.1;
  bool compute_covariance = true;

  Status Check() const;

  // The options of the stages, from the fields above.
  Zhang1dParameterization Parameterization() const;
  ClosedFormOptions ClosedForm() const;
  RefinementOptions Refinement() const;
  StartsOptions Starts() const;
};

struct Zhang1dSummary {
  bool success = false;
  int iterations = 0;         // Ceres iterations of the accepted start, all outlier rounds.
  double initial_cost = 0.0;  // Ceres cost (0.5 sum r^2, px^2) at the start.
  double final_cost = 0.0;
  int num_starts = 0;   // Starts refined (1 = the closed form sufficed).
  std::string message;  // Why it failed, or a one-line summary.
};

struct Zhang1dResult {
  Zhang1dState state;  // The refined estimate (or the closed form).
  // The distortion coefficients estimated in `state` (the others are 0), with their model name
  // and how it was chosen ("fixed by the options" or the selection's verdict).
  std::array<bool, kNumDistortionParams> estimated_distortion{};
  std::string distortion_model;
  std::string distortion_selection;
  std::vector<DistortionCandidate> distortion_candidates;  // Empty without the selection.
  CameraIntrinsics closed_form;                     // The closed-form intrinsics, for comparison.
  bool closed_form_ok = false;                      // False when the closed form was not real.
  std::vector<HangingId> hangings;                  // Hanging of each fixed point, ascending.
  std::vector<Eigen::Vector2d> fixed_point_images;  // Per hanging, pixels (step 1).
  std::vector<bool> used;                           // Per input observation: part of the estimate.
  std::vector<std::vector<bool>> inlier;  // Per input observation and bead: kept by the refinement.

  // At the refined estimate and noise (not computed, NaN standard deviations, without
  // Zhang1dOptions::compute_covariance or when the camera is not calibrated).
  Zhang1dCovariance covariance;

  double rms_px = 0.0;                 // RMS reprojection error of the inlier beads, per point.
  double sigma_px = 0.0;               // Noise estimated from the ML residuals (dof-corrected).
  double collinearity_sigma_px = 0.0;  // Noise from the line fits and intersection alone.
  // The noise that the collinearity of each instant's beads shows, robust to a few wrong beads
  // (median over instants; NaN with fewer than 3 beads per instant).
  double robust_collinearity_sigma_px = 0.0;
  int num_observations = 0;  // Beads in the final problem.
  int num_outliers = 0;      // Beads removed as outliers.
  int num_instants = 0;      // Instants used.
  // Singular values of the (normalized) V of (2.44), divided by the largest.
  std::array<double, 6> v_singular_values{};
  // Of the reduced information matrix (see the options), computed for the degeneracy verdict
  // even without the covariance.
  double reciprocal_condition = 0.0;
  // Singular values of the 3xN matrix of directions, divided by the largest: a planar swing has
  // a small third one, a nearly fixed direction small second and third ones.
  Eigen::Vector3d direction_spread = Eigen::Vector3d::Zero();
  std::vector<std::string> warnings;
  Zhang1dSummary summary;
};

// The whole pipeline. A Status error for invalid input or options; otherwise a result whose
// summary.success says whether the camera is calibrated (the message says why not: too few
// instants, degenerate motion, a closed form that is not real and no start that converged).
StatusOr<Zhang1dResult> CalibrateZhang1d(const Zhang1dInput& input,
                                         const Zhang1dOptions& options = {});

// --- The stages with the options of the pipeline, for tests and for callers that build their
// own pipeline (the stage headers have their own options). AbsoluteConic,
// IntrinsicsFromConicVector (zhang1d_closed_form.h) and Zhang1dCost (zhang1d_problem.h) come
// with this header.

// Step 2 for given fixed-point images (one per entry of `hangings`; SolveClosedForm).
// Observations with fewer than two moving beads, or not marked in `use` (when non-empty), are
// skipped; their directions are left zero. FailedPrecondition when the recovered conic is not
// real.
StatusOr<ClosedFormResult> ClosedFormZhang1d(const Zhang1dInput& input,
                                             const std::vector<HangingId>& hangings,
                                             const std::vector<Eigen::Vector2d>& fixed_point_images,
                                             const std::vector<bool>& use,
                                             const Zhang1dOptions& options = {});

// Covariance of the free parameters of `options` (fix_skew, fix_aspect_ratio,
// estimate_distortion) at `state` for isotropic pixel noise `sigma_px`, the directions
// eliminated through the Schur complement: the Cramer-Rao bound when `state` is the truth.
// `use` (when non-empty) selects observations; `inlier` (when non-empty) is per observation
// and per bead. FailedPrecondition when the reduced information matrix is singular.
StatusOr<Zhang1dCovariance> ComputeZhang1dCovariance(
    const Zhang1dInput& input, const std::vector<HangingId>& hangings, const Zhang1dState& state,
    double sigma_px, const Zhang1dOptions& options = {}, const std::vector<bool>& use = {},
    const std::vector<std::vector<bool>>& inlier = {});

}  // namespace plumb
