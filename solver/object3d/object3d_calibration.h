// SPDX-License-Identifier: Apache-2.0
// Calibration with a surveyed 3D target (seed section 2.3): per camera and view the normalized
// DLT of P (2.3.2) and its decomposition into A, R, t (2.3.3), then the maximum-likelihood
// refinement with distortion (2.17) of every camera and target placement together
// (solver/plane/target_bundle.h), and the covariance.
//
// Frames: world = the target's frame in its first view (the smallest view id): the surveyed
// coordinates, metres. A camera's cam_from_world maps world points into it. A view is one
// placement of the target; cameras that share a view id saw the same placement. Every camera
// must be connected to the first view through shared views. Pixels follow OpenCV.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "solver/calibration.h"
#include "solver/dataset.h"
#include "solver/intrinsics_covariance.h"
#include "solver/object3d/dlt.h"
#include "solver/plane/target_bundle.h"
#include "solver/rigid3.h"
#include "solver/status.h"

namespace plumb {

struct Object3dObservation {
  int camera = 0;  // Index into Object3dInput::cameras.
  int view = 0;    // Index into Object3dInput::views.
  int point = 0;   // Index into Object3dInput::points.
  Eigen::Vector2d uv{0.0, 0.0};
  int source_row = 0;  // Line of POINTS.csv, for messages (0 when not from a file).
};

struct Object3dInput {
  std::vector<CameraInfo> cameras;
  std::vector<std::string> point_names;  // The POINTS.csv `point` text of each point.
  std::vector<Eigen::Vector3d> points;   // Target frame, metres.
  std::vector<int64_t> views;            // View ids, ascending.
  std::vector<Object3dObservation> observations;

  Status Check() const;
};

struct Object3dOptions {
  DltOptions dlt;
  bool fix_skew = true;  // Hold the skew at 0 in the refinement (the DLT estimates it).
  // Distortion estimated in (2.17); the chapter's model is k1 k2.
  DistortionSet estimate_distortion{true, true, false, false, false};
  bool select_distortion = false;  // The 1D path's nested-model selection within the above.
  double distortion_test_level = 1e-3;
  bool refine = true;
  TargetBundleOptions bundle;
  double max_relative_focal_stddev = 0.1;
  bool compute_covariance = true;

  Status Check() const;
};

struct Object3dCameraResult {
  ProjectionDecomposition linear;  // The decomposition of its best view's DLT.
  int linear_view = -1;            // That view (index into views).
  CameraIntrinsics intrinsics;
  Rigid3d cam_from_world;
  IntrinsicsCovariance covariance;  // NaN standard deviations when not computed.
  Eigen::Matrix<double, 6, 6> pose_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  double rms_px = 0.0;
  int num_observations = 0;
  int num_views = 0;
};

struct Object3dSummary {
  bool success = false;
  int iterations = 0;
  double initial_cost = 0.0;
  double final_cost = 0.0;
  std::string message;
};

struct Object3dResult {
  std::vector<Object3dCameraResult> cameras;
  std::vector<Rigid3d> world_from_target;  // Per view (identity for the first).
  DistortionSet estimated_distortion{};
  std::string distortion_model;
  std::string distortion_selection;
  double rms_px = 0.0;
  double sigma_px = 0.0;
  std::vector<std::string> warnings;
  Object3dSummary summary;
};

// InvalidArgument for malformed input; FailedPrecondition naming the camera and view when a
// view's points are coplanar or too few (DLT degenerate), when a camera shares no view with the
// first view's cameras, or when no distortion model can be fitted.
StatusOr<Object3dResult> CalibrateObject3d(const Object3dInput& input,
                                           const Object3dOptions& options = {});

Calibration MakeObject3dCalibration(const Object3dInput& input, const Object3dResult& result);

}  // namespace plumb
