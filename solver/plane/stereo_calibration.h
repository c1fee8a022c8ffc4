// SPDX-License-Identifier: Apache-2.0
// Stereo calibration of two cameras from a planar board seen by both (seed end of section
// 2.4.9, eq. 2.30): each camera calibrated alone (planar_calibration.h), the relative pose
// R_s, t_s from the views both saw, then the joint maximum-likelihood refinement of both cameras,
// the shared per-view board poses and the relative pose, and its covariance.
//
// Frames: world = the left camera's frame. right_from_left maps left-camera points into the
// right camera: x_right = R_s x_left + t_s, so that for every view
//   R'_i = R_s R_i,  t'_i = R_s t_i + t_s
// (the seed prints R'_i = R_i R_s, t'_i = R_i t_s + t_i, which composes on the wrong side: with
// a board that moves, R_i^T R'_i changes from view to view while R'_i R_i^T is the fixed
// relative rotation). Views are paired by index. Thread-compatible.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "solver/calibration.h"
#include "solver/intrinsics_covariance.h"
#include "solver/plane/planar_calibration.h"
#include "solver/plane/target_bundle.h"
#include "solver/rigid3.h"
#include "solver/status.h"

namespace plumb {

struct StereoInput {
  CameraInfo left;
  CameraInfo right;
  std::vector<Eigen::Vector2d> board_points;  // Board frame, Z = 0, metres.
  // Pair i is left_views[i] and right_views[i]; a view without points is a board not found.
  std::vector<PlanarView> left_views;
  std::vector<PlanarView> right_views;

  Status Check() const;
};

struct StereoCalibrationOptions {
  // Each camera's own calibration (its distortion model is kept for the joint refinement).
  PlanarCalibrationOptions planar;
  TargetBundleOptions bundle;
  // A pair whose relative rotation R'_i R_i^T differs from the others' by more than this is left
  // out of the relative pose and of the joint problem for the right camera (the two detections
  // disagree, e.g. in the order of the corners), with a warning.
  double max_pair_rotation_disagreement_deg = 5.0;
  bool compute_covariance = true;

  Status Check() const;
};

struct StereoSummary {
  bool success = false;
  int iterations = 0;  // Ceres iterations of the joint refinement.
  double initial_cost = 0.0;
  double final_cost = 0.0;
  std::string message;
};

struct StereoCalibrationResult {
  PlanarCalibrationResult left_alone;  // The independent calibrations (the start).
  PlanarCalibrationResult right_alone;
  CameraIntrinsics left;
  CameraIntrinsics right;
  Rigid3d right_from_left;  // R_s, t_s.
  Eigen::Matrix<double, 6, 6> right_from_left_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  double baseline_m = 0.0;  // |t_s|: distance of the optical centres.
  double baseline_stddev_m = 0.0;
  IntrinsicsCovariance left_covariance;   // Of the joint refinement; NaN standard deviations when
  IntrinsicsCovariance right_covariance;  // not computed.
  std::vector<Rigid3d> left_from_board;   // Per pair (identity when neither camera saw it).
  int num_pairs_both = 0;                 // Pairs in which both cameras saw the board.
  double rms_px = 0.0;                    // Both cameras, per point.
  double left_rms_px = 0.0;
  double right_rms_px = 0.0;
  double sigma_px = 0.0;
  int left_observations = 0;
  int right_observations = 0;
  std::vector<std::string> warnings;
  StereoSummary summary;
};

// InvalidArgument for malformed input; FailedPrecondition (naming the camera) when a camera
// cannot be calibrated alone or no pair shows the board to both cameras.
StatusOr<StereoCalibrationResult> CalibrateStereo(const StereoInput& input,
                                                  const StereoCalibrationOptions& options = {});

// R_s from the rotations of the views both cameras saw (nearest rotation of sum R'_i R_i^T) and
// t_s by least squares from t'_i = R_s t_i + t_s.
Rigid3d RelativePoseFromViews(const std::vector<Rigid3d>& left_from_board,
                              const std::vector<Rigid3d>& right_from_board);

// CALIB.json of a stereo result: cameras `left` (the world frame: R = I, t = 0) and `right`
// (R_cam_from_world = R_s, t_cam_from_world = t_s, with its pose covariance).
Calibration MakeStereoCalibration(const StereoInput& input, const StereoCalibrationResult& result);

}  // namespace plumb
