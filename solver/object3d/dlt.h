// SPDX-License-Identifier: Apache-2.0
// The camera projection matrix P from 2D-3D correspondences (seed section 2.3.2) by the
// normalized direct linear transform, and its decomposition into A, R, t (2.3.3).
//
// The system of 2.3.2 is printed without the minus signs of its last four columns: the rows
// are [X Y Z 1 0 0 0 0 -uX -uY -uZ -u] and [0 0 0 0 X Y Z 1 -vX -vY -vZ -v] (from
// u (p3 . M) = p1 . M). In 2.3.3, K = B B^T has k_c = u0 v0 + gamma beta and k_v = v0^2 + beta^2
// (printed "c beta" and "gamma^2"); the printed extraction (2.7)-(2.11) then holds.
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "solver/camera_model.h"
#include "solver/rigid3.h"
#include "solver/status.h"

namespace plumb {

using ProjectionMatrix = Eigen::Matrix<double, 3, 4>;

struct DltOptions {
  // Hartley normalization of the image and object points before the linear solve.
  bool normalize = true;
  // Smallest accepted ratio of the target's spread off its best-fitting plane to its largest
  // spread (standard deviations): below it the points are coplanar and P is not unique.
  double min_thickness_ratio = 1e-3;

  Status Check() const;
};

struct DltResult {
  ProjectionMatrix p = ProjectionMatrix::Zero();  // |P|_F = 1.
  Eigen::VectorXd singular_values;                // Of the normalized system / the largest.
  double rms_px = 0.0;                            // Image distances of the linear estimate.
  double thickness_ratio = 0.0;                   // See DltOptions.
};

// At least 6 correspondences, finite, not coplanar. FailedPrecondition naming the problem.
StatusOr<DltResult> EstimateProjectionDlt(const std::vector<Eigen::Vector3d>& points,
                                          const std::vector<Eigen::Vector2d>& pixels,
                                          const DltOptions& options = {});

struct ProjectionDecomposition {
  CameraIntrinsics intrinsics;       // alpha, beta, gamma, u0, v0 (no distortion).
  Rigid3d cam_from_world;            // R (the nearest rotation) and t.
  Eigen::Matrix3d raw_rotation;      // A^-1 B before the nearest rotation.
  double orthogonality_error = 0.0;  // |raw R raw R^T - I|_F.
  Eigen::Vector3d rotation_axis{0, 0, 1};
  double rotation_angle_rad = 0.0;
};

// 2.3.3: K = B B^T normalized to K33 = 1, (2.7)-(2.11), R = A^-1 B, t = A^-1 b with the scale
// 1/sqrt(K33) and the sign that makes det R = +1; R replaced by the nearest rotation.
// FailedPrecondition when K is not a real camera (a negative square).
StatusOr<ProjectionDecomposition> DecomposeProjectionMatrix(const ProjectionMatrix& p);

// Rows of the camera matrix A[R t] of intrinsics and a pose (no distortion).
ProjectionMatrix ComposeProjectionMatrix(const CameraIntrinsics& intrinsics,
                                         const Rigid3d& cam_from_world);

}  // namespace plumb
