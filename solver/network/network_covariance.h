// SPDX-License-Identifier: Apache-2.0
// Covariance of the network bundle's parameters, and the Cramér-Rao bound: the Fisher
// information J^T J / sigma^2 of all bead reprojections with the per-instant string directions
// eliminated (Schur complement), the gauge camera's pose held fixed, inverted.
//
// Evaluated at the estimate (sigma estimated from the residuals) it is the covariance the
// calibration reports; evaluated at the ground truth with the true sigma it is the Cramér-Rao
// lower bound that an efficient estimator reaches (network_bundle_benchmark prints both).
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "solver/network/network_bundle.h"
#include "solver/network/network_failure.h"
#include "solver/status.h"

namespace plumb {

// The parameters of one camera in the covariance, in this order. The rotation is a small
// rotation vector applied on the left of R_cam_from_world (R' = exp([w]x) R, radians); the
// translation is that of t_cam_from_world (metres).
enum CameraParam {
  kParamFx = 0,
  kParamFy,
  kParamCx,
  kParamCy,
  kParamSkew,
  kParamK1,
  kParamK2,
  kParamP1,
  kParamP2,
  kParamK3,
  kParamRx,
  kParamRy,
  kParamRz,
  kParamTx,
  kParamTy,
  kParamTz,
  kNumCameraParams
};
// "fx", ..., "k3", "rx", ..., "tz"; kNumCameraParams + TimeParam: "time_offset", "line_delay".
const char* CameraParamName(int param);

// The continuous-time parameters of a camera (BundleProblem::continuous_time): its clock offset,
// ns, and its line delay, ns per row.
enum TimeParam { kParamTimeOffset = 0, kParamLineDelay, kNumTimeParams };

struct NetworkCovarianceOptions {
  BundleParameterization parameterization;  // Must be the one the bundle used.
  // Pixel noise per coordinate; 0 = estimate it from the inlier residuals,
  // sigma^2 = sum |r|^2 / (2 m - n) for m beads and n free parameters.
  double sigma_px = 0.0;
  // Refuse when the Jacobi-scaled information has an eigenvalue below this fraction of its
  // largest: some combination of parameters is not determined by the data.
  double min_relative_eigenvalue = 1e-10;
  int num_threads = 0;  // 0 = the machine's hardware threads.
  // Optional camera names for messages (indexed like BundleProblem::cameras).
  std::vector<std::string> camera_names;

  Status Check(int num_cameras) const;
};

struct NetworkCovariance {
  // Position of each camera parameter in `covariance`, -1 when it is held fixed (or the camera
  // has no inlier observation).
  std::vector<std::array<int, kNumCameraParams>> camera_index;
  std::vector<std::array<int, 3>> fixed_point_index;  // Per hanging.
  // Per camera, the position of its time parameters (TimeParam order), -1 when held fixed or
  // the model is off.
  std::vector<std::array<int, kNumTimeParams>> time_index;
  Eigen::MatrixXd information;    // Reduced Fisher information, 1 / unit^2.
  Eigen::MatrixXd covariance;     // Its inverse.
  double sigma_px = 0.0;          // Noise level used (given or estimated).
  int num_residuals = 0;          // 2 per inlier bead.
  int num_parameters = 0;         // Free parameters, directions included.
  double condition_number = 0.0;  // Of the Jacobi-scaled information.

  // Standard deviation of one camera parameter; 0 when it is held fixed.
  double StdDev(int camera, int param) const;
  // Standard deviation of a camera's time parameter (TimeParam), ns or ns per row; 0 when held.
  double TimeStdDev(int camera, int param) const;
  // 6x6 covariance of [rotation vector, translation] of a camera's pose (zero for the gauge).
  Eigen::Matrix<double, 6, 6> PoseCovariance(int camera) const;
  // 16x16 covariance of all of a camera's parameters, in CameraParam order (zero where fixed).
  Eigen::Matrix<double, kNumCameraParams, kNumCameraParams> CameraCovariance(int camera) const;
  Eigen::Matrix3d FixedPointCovariance(int hanging) const;
};

// Uses the inlier observations of active cameras. FailedPrecondition naming the parameters
// when the information is singular (the data do not determine them): kCameraUndetermined with
// the camera of the first camera parameter named, kUndetermined when no camera parameter is
// (a fixed point, no degree of freedom for the noise, no inlier or no free parameter).
NetworkStatusOr<NetworkCovariance> ComputeNetworkCovariance(
    const BundleProblem& problem, const NetworkCovarianceOptions& options);

// J^T J of the inlier observations of the active cameras (1 / (px^2 unit^2), no 1 / sigma^2),
// the directions eliminated, evaluated at the problem's parameter values whatever its residuals,
// in the full layout: the kNumCameraParams of camera c from kNumCameraParams * c, then the 3
// coordinates of hanging h from kNumCameraParams * cameras + 3 * h, then (continuous-time model
// only) the kNumTimeParams of camera c. For adding the information
// of data not yet taken (solver/network/next_hanging.h) to a NetworkCovariance's. Expects a
// problem that passed Check().
Eigen::MatrixXd FullLayoutInformation(const BundleProblem& problem, int num_threads);

}  // namespace plumb
