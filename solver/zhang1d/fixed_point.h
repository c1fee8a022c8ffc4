// SPDX-License-Identifier: Apache-2.0
// The image of the fixed point of the bead string (Zhang (2004), §2.5.6): the point where the
// images of the string at all instants meet.
//
// Every instant gives an image line fitted to its moving beads, with the 3x3 covariance of the
// line l = (n, q) (n^T m + q = 0 for points m on it). A hidden fixed point is the
// weighted least-squares intersection of the lines (2.47), weights w_i = 1 / (a~^T Lambda_i a~)
// recomputed from the current estimate a. A visible fixed point also has one observation a_i per
// instant, combined with the lines by (2.48). Both start from a robust estimate (least median of
// squares over pairs of lines, or the median of the a_i) and use a robust loss in the
// reweighting, so that a few wrong lines (a mis-identified bead, a bead of another string) do
// not move the result.
//
// All quantities are pixels. Line covariances are computed for a pixel noise of 1 px and scaled
// by the noise level estimated from the residuals. Thread-compatible: no shared state.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "solver/status.h"

namespace plumb {

// A line fitted to the image points of the beads of one instant.
struct ImageLine {
  // l = (n, q) with |n| = 1 (Hessian normal form), so that l^T m~ is the signed distance of m
  // to the line in pixels. Zhang (2004) normalizes |l| = 1 instead; in pixel coordinates that makes
  // l^T m~ saturate (|l^T m~| < 1) wherever the line passes within a few pixels of the image
  // origin, and the first-order weights below would no longer describe it.
  Eigen::Vector3d l = Eigen::Vector3d::Zero();
  // Covariance Lambda of l for independent isotropic point noise of 1 px (first order); the
  // variance of the distance of a point m is m~^T Lambda m~.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  Eigen::Vector2d centroid = Eigen::Vector2d::Zero();   // Of the fitted points, pixels.
  Eigen::Vector2d direction = Eigen::Vector2d::Zero();  // Unit vector along the line.
  double spread_px2 = 0.0;    // Sum of squared positions along the line about the centroid.
  double residual_px2 = 0.0;  // Sum of squared orthogonal distances of the points to the line.
  int num_points = 0;

  // Signed distance of a point to the line, pixels.
  double Distance(const Eigen::Vector2d& m) const;
  // Variance of l^T m~ for the covariance above (unit pixel noise): a~^T Lambda a~, px^2.
  // Always > 0.
  double Variance(const Eigen::Vector2d& m) const;
};

// Total-least-squares line through >= 2 points (isotropic noise). False when the points do not
// define a line (fewer than 2, or all at one place).
bool FitImageLine(const std::vector<Eigen::Vector2d>& points, ImageLine* line);

struct FixedPointOptions {
  enum class Loss { kNone, kHuber, kCauchy };
  // Robust loss on the normalized residuals in the reweighting iterations.
  Loss loss = Loss::kHuber;
  // Threshold of the loss, in units of the estimated noise standard deviation (> 0).
  double loss_scale_sigmas = 2.5;
  // Start from the least median of squares over pairs of lines (hidden) or from the median of
  // the observations (visible); otherwise from the unweighted least-squares solution.
  bool robust_start = true;
  // Pairs of lines tried by the least-median start (all pairs when there are fewer).
  int max_start_samples = 300;
  // Residuals beyond this many estimated sigmas are outliers (weight 0 in every iteration).
  double outlier_sigmas = 5.0;
  // Reweighting iterations (>= 1); stops earlier when the point moves less than `tolerance_px`.
  int max_iterations = 20;
  double tolerance_px = 1e-9;
  // Seed of the random sampling of pairs (the result is deterministic for a given seed).
  uint64_t seed = 1;
  // Smallest accepted ratio of the eigenvalues of the 2x2 normal matrix: below it the lines are
  // (nearly) parallel and do not locate an intersection.
  double min_conditioning = 1e-10;

  Status Check() const;
};

struct FixedPointSummary {
  bool success = false;
  int iterations = 0;
  double final_cost = 0.0;  // Sum of squared normalized residuals (in units of sigma^2 = 1 px^2).
  std::string message;
};

struct FixedPointResult {
  Eigen::Vector2d image_point = Eigen::Vector2d::Zero();  // Pixels.
  Eigen::Matrix2d covariance = Eigen::Matrix2d::Zero();   // Pixels^2, at the estimated sigma.
  double sigma_px = 0.0;       // Noise of the bead positions estimated from the inlier residuals.
  int degrees_of_freedom = 0;  // Of that estimate: inlier scalar residuals - 2.
  std::vector<bool> line_inlier;   // Per input line.
  std::vector<bool> point_inlier;  // Per observation of a visible fixed point.
  int num_outliers = 0;
  FixedPointSummary summary;
};

// Hidden fixed point (2.47): the weighted intersection of >= 2 lines. FailedPrecondition when
// the lines are (nearly) parallel or concurrent nowhere in particular.
StatusOr<FixedPointResult> EstimateHiddenFixedPoint(const std::vector<ImageLine>& lines,
                                                    const FixedPointOptions& options = {});

// Visible fixed point (2.48): observations `points` (same noise as the beads) and `lines` (fitted
// to the moving beads only, so that both are independent). Either may be empty but not both.
StatusOr<FixedPointResult> EstimateVisibleFixedPoint(const std::vector<ImageLine>& lines,
                                                     const std::vector<Eigen::Vector2d>& points,
                                                     const FixedPointOptions& options = {});

}  // namespace plumb
