// SPDX-License-Identifier: Apache-2.0
// Single-camera calibration from a planar target seen in several orientations (seed section
// 2.4): a homography per view (appendix 2.8), the closed form from V b = 0 (2.26; with the
// skewless constraint for two views or when the skew is held), the extrinsics with the nearest
// rotation, the distortion by linear least squares (2.28) and the full maximum-likelihood
// refinement (2.29) with the distortion coefficients of the options (or the 1D path's
// nested-model selection), then the covariance of the intrinsics.
//
// Frames: the board lies in the plane Z = 0 of its own frame (metres); cam_from_board[i] maps
// board points of view i into the camera frame (x right, y down, z forward). Pixels: OpenCV.
// Thread-compatible.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "solver/calibration.h"
#include "solver/camera_model.h"
#include "solver/dataset.h"
#include "solver/intrinsics_covariance.h"
#include "solver/plane/homography.h"
#include "solver/plane/target_bundle.h"
#include "solver/rigid3.h"
#include "solver/status.h"

namespace plumb {

// One image of the board: the detected points (indices into PlanarInput::board_points).
struct PlanarView {
  std::string name;  // The image file or a view id, for messages.
  std::vector<int> point_ids;
  std::vector<Eigen::Vector2d> uv;  // Pixels, same order as point_ids.
};

struct PlanarInput {
  CameraInfo camera;                          // id and image size (0 x 0 when unknown).
  std::vector<Eigen::Vector2d> board_points;  // (X, Y) on the board's Z = 0 plane, metres.
  std::vector<PlanarView> views;

  // Finite values, ids in range and unique per view, uv and point_ids of equal length.
  Status Check() const;
};

struct PlanarCalibrationOptions {
  HomographyOptions homography;
  // Hold the skew at 0 in the closed form and the refinement (rectangular pixels, as OpenCV).
  // With exactly two usable views the skew is held whatever this says (2.26, n = 2).
  bool fix_skew = true;
  // Distortion coefficients (k1 k2 p1 p2 k3) estimated; the chapter's default is k1 k2.
  DistortionSet estimate_distortion{true, true, false, false, false};
  // Take estimate_distortion as the largest model and select within it as the 1D path does
  // (Zhang1dOptions::select_distortion): the smallest nested model no larger one beats.
  bool select_distortion = false;
  double distortion_test_level = 1e-3;  // In (0, 1).
  bool refine = true;                   // Off: the closed form and the linear distortion only.
  TargetBundleOptions bundle;
  // Views whose board orientations all lie within this angle of each other are parallel: the
  // degenerate configuration of section 2.4.3 (the closed form then has no unique solution).
  double min_view_angle_deg = 3.0;
  // Smallest accepted ratio of the second-smallest to the largest singular value of V (2.26).
  double min_conic_singular_ratio = 1e-8;
  // A result whose fx or fy standard deviation exceeds this fraction of its value fails.
  double max_relative_focal_stddev = 0.1;
  bool compute_covariance = true;

  Status Check() const;
};

struct PlanarSummary {
  bool success = false;
  int iterations = 0;         // Ceres iterations of the final refinement.
  double initial_cost = 0.0;  // 0.5 sum r^2 (px^2) at its start.
  double final_cost = 0.0;
  std::string message;
};

struct PlanarCalibrationResult {
  CameraIntrinsics intrinsics;                // The refined estimate.
  CameraIntrinsics closed_form;               // The closed form (2.26), distortion 0.
  std::vector<bool> used;                     // Per input view: part of the estimate.
  std::vector<std::string> skipped;           // "<view>: <reason>" per unused view.
  std::vector<Rigid3d> cam_from_board;        // Per input view (identity when unused).
  std::vector<double> view_rms_px;            // Per input view (NaN when unused).
  std::vector<Eigen::Matrix3d> homographies;  // Per input view (zero when unused).
  DistortionSet estimated_distortion{};
  std::string distortion_model;      // DistortionModelName of estimated_distortion.
  std::string distortion_selection;  // "fixed by the options" or the selection's verdict.
  std::vector<DistortionCandidate> distortion_candidates;
  IntrinsicsCovariance covariance;  // NaN standard deviations when not computed.
  double rms_px = 0.0;              // Per point (sqrt(mean(dx^2 + dy^2))), every used point.
  double sigma_px = 0.0;            // Noise from the residuals (dof-corrected).
  int num_views = 0;
  int num_observations = 0;
  double view_angle_spread_deg = 0.0;     // Largest angle between two board orientations.
  Eigen::VectorXd conic_singular_values;  // Of V (2.26), divided by the largest.
  std::vector<std::string> warnings;
  PlanarSummary summary;
};

// The whole pipeline. InvalidArgument for malformed input or options; FailedPrecondition when the
// method cannot work on the data: fewer than 2 usable views, all views parallel (2.4.3), a closed
// form that is not real. Otherwise a result whose summary says whether the refinement converged
// and the intrinsics are determined (relative focal standard deviation within the options).
StatusOr<PlanarCalibrationResult> CalibratePlanar(const PlanarInput& input,
                                                  const PlanarCalibrationOptions& options = {});

// --- The stages, for tests and for the stereo and 3D paths.

// v_ij of (2.24): h_i^T B h_j = v_ij^T b with b = [B11 B12 B22 B13 B23 B33], h_i the i-th
// column of H (0-based i, j).
Eigen::Matrix<double, 6, 1> ConicConstraint(const Eigen::Matrix3d& h, int i, int j);

struct PlanarClosedForm {
  CameraIntrinsics intrinsics;
  Eigen::VectorXd singular_values;  // Of V, divided by the largest.
};

// The closed form of 2.4.4 from at least 2 homographies (image_from_board). The image points
// are normalized by `image_normalization` (a similarity, pixels -> normalized) first, so that V
// is well conditioned. `zero_skew` imposes B12 = 0 (the skewless constraint). FailedPrecondition
// when V does not determine b or b is not a real camera.
StatusOr<PlanarClosedForm> ClosedFormFromHomographies(
    const std::vector<Eigen::Matrix3d>& homographies, bool zero_skew,
    const Eigen::Matrix3d& image_normalization = Eigen::Matrix3d::Identity(),
    double min_singular_ratio = 1e-8);

// The pose of the board from its homography and the intrinsics (2.4.4): r1, r2, t from
// lambda A^-1 [h1 h2 h3], the sign so that the board is in front of the camera, the rotation
// [r1 r2 r1 x r2] replaced by the nearest rotation.
Rigid3d PoseFromHomography(const Eigen::Matrix3d& intrinsics_matrix, const Eigen::Matrix3d& h);

// The largest angle (degrees) between the normals of two boards, from their homographies and
// a camera matrix (any plausible one: exactly parallel boards give 0 whatever it is).
double ViewAngleSpreadDeg(const std::vector<Eigen::Matrix3d>& homographies,
                          const Eigen::Matrix3d& intrinsics_matrix);

// The Calibration (CALIB.json) of a planar result. World frame = the camera frame (R = I,
// t = 0, as the 1D single-camera path); the board poses are not part of it.
Calibration MakePlanarCalibration(const PlanarInput& input, const PlanarCalibrationResult& result);

}  // namespace plumb
