// SPDX-License-Identifier: Apache-2.0
// Calibrate: the one entry point from a Dataset (rig + bead observations) to a Calibration.
// `plumb solve` and plumbd call it. It dispatches on the rig: a single camera runs the 1D
// calibration of solver/zhang1d/zhang1d.h in that camera's frame (world = camera: R = I, t = 0); a
// rig of several cameras runs the network path.
#pragma once

#include <array>
#include <string>

#include "solver/calibration.h"
#include "solver/camera_model.h"
#include "solver/dataset.h"
#include "solver/network/network_calibrate.h"
#include "solver/status.h"
#include "solver/zhang1d/zhang1d.h"

namespace plumb {

struct CalibrateOptions {
  // Per-camera 1D calibration (fixed point, closed form, refinement, degeneracy verdict): the
  // whole single-camera path, and the per-camera initialization of the network path.
  Zhang1dOptions zhang1d;
  // The network path (rigs of several cameras). Its single-camera starts take `zhang1d`
  // (robust loss, thresholds, ...) with the skew and distortion choice of
  // network.parameterization (by default k1 k2 p1 p2 estimated, skew held at 0).
  NetworkCalibrationOptions network;

  Status Check() const;
};

// The distortion choice of `plumb solve --distortion` and plumbd's `solver.distortion`, into
// both paths of `options`:
//  - "auto": a single camera estimates the smallest of none < k1 < k1k2 < k1k2p1p2 that no
//    larger one beats (Zhang1dOptions::select_distortion); several cameras estimate k1 k2 p1 p2
//    jointly (a lens' tangential part left out would go into the principal point);
//  - "auto:MODEL": the same within MODEL, several cameras estimate MODEL;
//  - a MODEL (ParseDistortionModel() of solver/camera_model.h: a preset or a comma list):
//    estimated as given.
// InvalidArgument naming the accepted forms for anything else (options unchanged).
Status SetDistortionChoice(const std::string& choice, CalibrateOptions* options);

// Validates the dataset (Dataset::Check) and the options, then calibrates. Errors: invalid
// input (kInvalidArgument / kOutOfRange), a camera that cannot be calibrated (kFailedPrecondition
// with the camera id and the reason: too few instants, degenerate motion, ...), a rig the
// available paths do not handle (kUnimplemented).
StatusOr<Calibration> Calibrate(const Dataset& dataset, const CalibrateOptions& options = {});

// The single-camera path for camera `camera` of the dataset: its 1D calibration, expressed as a
// Calibration whose world frame is that camera's frame. Other cameras of the rig are ignored.
StatusOr<Calibration> CalibrateSingleCamera(const Dataset& dataset, CameraIndex camera,
                                            const CalibrateOptions& options = {});

// Fraction of the cells of a `grid` x `grid` partition of the image that hold at least one of
// the points (0 when the image size is unknown).
double ImageCoverage(const std::vector<Eigen::Vector2d>& points, int width, int height,
                     int grid = 8);

}  // namespace plumb
