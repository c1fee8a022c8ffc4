// SPDX-License-Identifier: Apache-2.0
// The homography between a planar target and its image (seed appendix 2.8): the normalized
// direct linear transform, then the maximum-likelihood refinement of the image distances in
// Ceres (the nine entries on the unit sphere, so the scale is no free direction).
//
// H maps board coordinates (X, Y, 1) (metres, the board's Z = 0 plane) to pixels:
// s [u v 1]^T = H [X Y 1]^T, pixels in the OpenCV convention. H is returned with |H|_F = 1 and
// H(2, 2) >= 0.
#pragma once

#include <ceres/autodiff_cost_function.h>

#include <Eigen/Core>
#include <string>
#include <vector>

#include "solver/status.h"

namespace plumb {

struct HomographyOptions {
  // Hartley normalization of both point sets before the DLT (off only to show why it is on).
  bool normalize = true;
  // Maximum-likelihood refinement of the image distances after the DLT.
  bool refine = true;
  int max_iterations = 50;
  double function_tolerance = 1e-14;
  double parameter_tolerance = 1e-14;
  // Smallest accepted ratio of the second-smallest to the largest singular value of the
  // (normalized) DLT system: below it the points do not determine H (collinear points).
  double min_singular_ratio = 1e-9;

  Status Check() const;
};

struct HomographySummary {
  bool success = false;
  int iterations = 0;         // Ceres iterations of the refinement (0 without it).
  double initial_cost = 0.0;  // 0.5 sum of squared image distances, px^2, at the DLT.
  double final_cost = 0.0;
  std::string message;
};

struct HomographyResult {
  Eigen::Matrix3d image_from_board = Eigen::Matrix3d::Identity();
  double rms_px = 0.0;  // RMS image distance per point: sqrt(mean(dx^2 + dy^2)).
  // Singular values of the normalized DLT system divided by the largest (9 values).
  Eigen::VectorXd dlt_singular_values;
  HomographySummary summary;
};

// At least 4 correspondences, finite, board points not all on one line. InvalidArgument for
// malformed input; FailedPrecondition when the points do not determine H.
StatusOr<HomographyResult> EstimateHomography(const std::vector<Eigen::Vector2d>& board_points,
                                              const std::vector<Eigen::Vector2d>& image_points,
                                              const HomographyOptions& options = {});

// The image of a board point under H (no check of the sign of the depth).
Eigen::Vector2d ApplyHomography(const Eigen::Matrix3d& h, const Eigen::Vector2d& board_point);

// Residual of one correspondence for Ceres autodiff: the pixel predicted by the 9 entries of H
// (row-major) minus the observed pixel.
class HomographyReprojectionError {
 public:
  HomographyReprojectionError(const Eigen::Vector2d& board_point, const Eigen::Vector2d& observed)
      : board_(board_point), observed_(observed) {}

  template <typename T>
  bool operator()(const T* h, T* residuals) const {
    const T x(board_.x()), y(board_.y());
    const T w = h[6] * x + h[7] * y + h[8];
    if (w == T(0)) return false;
    residuals[0] = (h[0] * x + h[1] * y + h[2]) / w - T(observed_.x());
    residuals[1] = (h[3] * x + h[4] * y + h[5]) / w - T(observed_.y());
    return true;
  }

  static ceres::CostFunction* Create(const Eigen::Vector2d& board_point,
                                     const Eigen::Vector2d& observed) {
    return new ceres::AutoDiffCostFunction<HomographyReprojectionError, 2, 9>(
        new HomographyReprojectionError(board_point, observed));
  }

 private:
  Eigen::Vector2d board_;
  Eigen::Vector2d observed_;
};

}  // namespace plumb
