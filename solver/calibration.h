// SPDX-License-Identifier: Apache-2.0
// Calibration: the result users come for. Per camera intrinsics, distortion and pose with their
// uncertainties and quality figures, the fixed points, and the definition of the world frame.
// Written as CALIB.json by `plumb solve`, published as calibration_t by plumbd.
#pragma once

#include <Eigen/Core>
#include <array>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "solver/camera_model.h"
#include "solver/dataset.h"
#include "solver/rigid3.h"

namespace plumb {

struct CameraCalibration {
  CameraInfo camera;
  CameraIntrinsics intrinsics;
  Rigid3d cam_from_world;

  // Covariance-based standard deviations (1 sigma); 0 for a parameter held fixed, NaN when the
  // covariance could not be computed.
  std::array<double, kNumIntrinsicParams> intrinsics_stddev{};   // fx fy cx cy skew
  std::array<double, kNumDistortionParams> distortion_stddev{};  // k1 k2 p1 p2 k3
  // Covariance of the pose: [rotation as a small rotation vector applied on the left of
  // R_cam_from_world (rad), translation of t_cam_from_world (m)], 6x6.
  Eigen::Matrix<double, 6, 6> pose_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  // Timing (the network bundle's continuous-time model): an observation of this camera happened
  // at its frame's time_ns + time_offset_ns + line_delay_ns * row, on the clock of the reference
  // camera (whose offset is 0; see Calibration::world_frame). NaN when not estimated (no
  // timestamps); the standard deviations are 0 for a value held fixed, NaN when unknown.
  double time_offset_ns = std::nan("");
  double time_offset_stddev_ns = std::nan("");
  double line_delay_ns = std::nan("");  // 0 for a global shutter.
  double line_delay_stddev_ns = std::nan("");

  bool calibrated = false;   // False for a camera that could not be calibrated (see warnings).
  double rms_px = 0.0;       // RMS reprojection error of this camera's inlier beads.
  int num_observations = 0;  // Beads used.
  int num_outliers = 0;      // Beads rejected as outliers.
  int num_instants = 0;      // Instants in which this camera saw the string.
  double coverage = 0.0;     // Fraction of the cells of an image grid that hold a bead, 0..1.
  std::vector<std::string> warnings;
  // The distortion coefficients estimated ("none", "k1k2", "k1k2p1p2", "full" or a comma list;
  // the others are held at 0) and how that model was chosen; empty when not recorded.
  std::string distortion_model;
  std::string distortion_selection;
};

// Where to hang the string next (CALIB.json `suggested_hangings`) and what a swing there is
// predicted to give (solver/network/next_hanging.h). A camera's centre standard deviation is
// sqrt(trace) of the covariance of its centre, metres, relative to the gauge camera.
struct SuggestedHanging {
  Eigen::Vector3d fixed_point_world{0.0, 0.0, 0.0};  // Metres, on the plane of the fixed points.
  // Mean and largest over the posed cameras (the gauge excepted) of the centre standard
  // deviation after a hanging there, and now.
  double predicted_mean_center_stddev_m = 0.0;
  double predicted_max_center_stddev_m = 0.0;
  double current_mean_center_stddev_m = 0.0;
  double current_max_center_stddev_m = 0.0;
  std::vector<std::string> cameras_gaining;  // Ids, the largest gain first.
};

struct Calibration {
  int64_t created_unix_ns = 0;
  std::string calibration_id;
  std::vector<CameraCalibration> cameras;
  std::vector<Eigen::Vector3d> fixed_points_world;  // One per hanging, metres.
  // How the world frame is defined, in words (origin, axes), so that a reader of CALIB.json or a
  // calibration_t subscriber knows it.
  std::string world_frame;
  double rms_px = 0.0;  // Overall RMS reprojection error of the inlier beads.
  // Free triangulation of beads compared with the known spacings (std/mean of the spacing
  // error); NaN when it cannot be computed (a single camera).
  double bead_spacing_error_pct = 0.0;
  double bead_spacing_error_mm = 0.0;
  int num_instants = 0;
  int num_observations = 0;
  int num_outliers = 0;
  bool success = false;
  std::string message;                               // Why it failed, or a one-line summary.
  std::vector<std::string> warnings;                 // Weak coverage, weakly connected cameras, ...
  std::vector<SuggestedHanging> suggested_hangings;  // Best first; empty when not computed.

  // Index of the camera with this id, or -1.
  int FindCamera(const std::string& id) const;
};

// An empty calibration stamped now: created_unix_ns and calibration_id "<id_prefix>-<ns>".
Calibration NewCalibration(const std::string& id_prefix = "plumb");

}  // namespace plumb
