// SPDX-License-Identifier: Apache-2.0
// Calibration of a camera network from its bead observations: the multi-camera path of
// Calibrate() (solver/calibrate.h). Initial values (solver/network/network_init.h), joint bundle
// adjustment (solver/network/network_bundle.h), resection of cameras the 1D method could not start,
// covariance (solver/network/network_covariance.h), quality (solver/network/quality.h) and the
// world frame (solver/network/world_frame.h), gathered into a plumb::Calibration.
//
// Cameras that share no (or too few) instants with the main group are reported by name and
// left uncalibrated; a swing in one plane, or data that do not determine the parameters, is
// refused with the reason. Thread-compatible.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "solver/calibration.h"
#include "solver/dataset.h"
#include "solver/network/network_bundle.h"
#include "solver/network/network_covariance.h"
#include "solver/network/network_failure.h"
#include "solver/network/network_init.h"
#include "solver/network/next_hanging.h"
#include "solver/network/quality.h"
#include "solver/network/wand_init.h"
#include "solver/network/world_frame.h"
#include "solver/status.h"

namespace plumb {

struct NetworkCalibrationOptions {
  // Which parameters are estimated (distortion model, skew). The gauge camera is chosen by the
  // initialization (the root of the overlap tree); `parameterization.gauge_camera` is ignored.
  BundleParameterization parameterization;
  NetworkInitOptions init;  // Its zhang.estimate_distortion / fix_skew are derived (below).
  // The initialization of a dataset with a free wand (RIG.yaml string.motion: free), which no
  // single-camera method can start: pairwise essential matrices (solver/network/wand_init.h).
  WandInitOptions wand_init;
  NetworkBundleOptions bundle;  // Its parameterization is replaced by the one above.
  QualityOptions quality;
  NextHangingOptions next_hanging;  // Its num_threads 0 = the bundle's.
  // Distortion coefficients estimated in the single-camera starts: at most those of
  // `parameterization`, and by default only the radial ones (1D data constrain tangential
  // distortion weakly; the joint bundle estimates it).
  std::array<bool, kNumDistortionParams> init_distortion{true, true, false, false, false};
  // Cameras the 1D method could not start are posed by DLT resection from the instants the
  // others reconstructed, when they saw at least this many of them (0 = never).
  int min_resection_instants = 20;
  // A camera whose focal length is this uncertain (sd / f) after the bundle is left
  // uncalibrated: the data do not determine it.
  double max_relative_focal_stddev = 0.05;
  // The continuous-time model of the bundle (free-running and rolling-shutter cameras, see
  // solver/network/network_bundle.h): on when at least two cameras carry timestamps; false: every
  // camera is taken as triggered at the instant (the synchronized model).
  bool continuous_time = true;
  // Frames are related through their timestamps, not their instant numbers: when at least two
  // cameras carry time_ns and their instants do not follow the times (free-running cameras with
  // their own counters, or offsets beyond a frame period), the cameras' coarse clock offsets are
  // estimated from the swing and the instants regrouped by time (solver/network/
  // coarse_offsets.h), with either time model; the offsets start the continuous-time model.
  bool group_by_time = true;
  std::function<void(const std::string&)> progress;

  Status Check() const;
};

struct NetworkCalibrationResult {
  Calibration calibration;
  // The final bundle in the world frame (parameters, observations with inlier flags).
  BundleProblem problem;
  WorldFrame world_frame;
  int gauge_camera = -1;
  // Covariance in the bundle frame of the gauge camera (pose blocks relative to it).
  NetworkCovariance covariance;
  bool has_covariance = false;
  NetworkBundleSummary bundle;
  QualityReport quality;
  // Where to hang the string next (world frame); empty when it could not be predicted.
  NextHangingResult next_hangings;
  std::vector<int> disconnected_cameras;  // Not calibrated: no usable overlap with the rest.
  // Wall time of the stages and of the whole, seconds.
  double init_seconds = 0.0;
  double bundle_seconds = 0.0;
  double covariance_seconds = 0.0;
  double quality_seconds = 0.0;
  double next_hanging_seconds = 0.0;
  double seconds = 0.0;
};

// InvalidArgument (kInvalidInput) for a dataset that fails validation; FailedPrecondition (with
// the reason) when the network cannot be calibrated: no camera starts (kNoCameraStarted),
// degenerate motion (kPlanarSwing), or parameters the data do not determine (kUndetermined,
// or kCameraUndetermined naming a camera that cannot be left out: the gauge camera, or the last
// one when every attempt to leave cameras out failed). A camera that can be left out is: it is
// reported uncalibrated with the reason, and the rest calibrated.
NetworkStatusOr<NetworkCalibrationResult> CalibrateNetwork(
    const Dataset& dataset, const NetworkCalibrationOptions& options);

}  // namespace plumb
