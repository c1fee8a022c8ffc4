// SPDX-License-Identifier: Apache-2.0
// The data every stage of the single-camera 1D calibration shares
// (solver/zhang1d/zhang1d.h is the pipeline): the observations of one camera,
// the estimate, the per-observation facts derived from them once, the free
// parameters of the camera and the reprojection cost.
//
// Frames and units: the camera frame, metres and pixels (OpenCV convention).
// Bead k of instant i is at fixed_point_in_cam[hanging(i)] + d_k *
// direction_in_cam[i], |direction| = 1. Thread-compatible: plain data and pure
// functions.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "solver/camera_model.h"
#include "solver/dataset.h"
#include "solver/ids.h"
#include "solver/status.h"

namespace plumb {

// Usable instants the 1D calibration needs (Zhang (2004), §2.5.4: the 6
// unknowns of x).
constexpr int kZhang1dMinInstants = 6;

// The beads of the string one camera saw at one instant.
struct StringObservation {
  InstantId instant{0};
  HangingId hanging{0};
  std::vector<int> beads;           // Indices into BeadString::bead_distances_m, each once.
  std::vector<Eigen::Vector2d> uv;  // Pixels, same order as `beads`.
};

struct Zhang1dInput {
  BeadString string;
  int image_width = 0;  // Pixels; 0 when unknown (then the fallback starts use the data).
  int image_height = 0;
  std::vector<StringObservation> observations;

  // The observations of camera `camera` of `dataset`, one per instant (sorted
  // by instant).
  static StatusOr<Zhang1dInput> FromDataset(const Dataset& dataset, CameraIndex camera);
  // A valid string, finite coordinates, bead indices in range and unique per
  // instant, unique instants, one hanging per instant.
  Status Check() const;
};

// What a closed form or a refinement estimates.
struct Zhang1dState {
  CameraIntrinsics intrinsics;
  std::vector<Eigen::Vector3d> fixed_points_in_cam;  // Per hanging (index in `hangings`).
  std::vector<Eigen::Vector3d> directions_in_cam;    // Per observation (index in `observations`).
};

// The per-observation facts of a valid input that every stage needs.
struct Zhang1dProblem {
  std::vector<HangingId> hangings;       // Ascending.
  std::vector<int> hanging_index;        // Per observation, index into `hangings`.
  std::vector<bool> usable;              // >= 2 moving beads.
  std::vector<std::vector<int>> moving;  // Per observation, positions in beads/uv with d > 0.
  std::vector<int> fixed_bead;           // Per observation, position of the d = 0 bead or -1.

  static Zhang1dProblem FromInput(const Zhang1dInput& input);
  // Observation i is usable and selected by `use` (every observation when `use`
  // is empty).
  bool Takes(const std::vector<bool>& use, size_t i) const {
    return usable[i] && (use.empty() || use[i]);
  }
};

// Which camera parameters a stage estimates; the others are held (skew at 0, fy
// at aspect_ratio * fx, the distortion coefficients not estimated at 0).
struct Zhang1dParameterization {
  bool fix_skew = false;
  bool fix_aspect_ratio = false;
  double aspect_ratio = 1.0;  // Used when fix_aspect_ratio (> 0).
  std::array<bool, kNumDistortionParams> estimate_distortion{};

  Status Check() const;
  bool AnyDistortion() const;
  // Tangent basis of the intrinsics block [fx fy cx cy skew]: a fixed skew
  // drops the skew column, a fixed aspect ratio merges fx and fy into (1,
  // aspect_ratio) along one column.
  Eigen::MatrixXd IntrinsicsBasis() const;
  // Columns of the estimated coefficients of [k1 k2 p1 p2 k3].
  Eigen::MatrixXd DistortionBasis() const;
  // Free parameters of the camera block (intrinsics and distortion).
  int NumFreeCameraParameters() const;
  // Sets the held parameters of `intrinsics` to their held values.
  void Apply(CameraIntrinsics* intrinsics) const;
};

// Sum of squared reprojection errors of observation i for a direction n (inf
// when a bead is not in front of the camera); `inlier` (optional) masks beads.
double InstantCost(const Zhang1dInput& input, size_t i, const CameraIntrinsics& camera,
                   const Eigen::Vector3d& fixed_point, const Eigen::Vector3d& n,
                   const std::vector<bool>* inlier = nullptr);

// "fx .. fy .. cx .. cy .. skew ..", for messages.
std::string DescribeIntrinsics(const CameraIntrinsics& c);

// Half the sum of squared reprojection errors (Ceres' cost, px^2) of the used
// observations.
double Zhang1dCost(const Zhang1dInput& input, const std::vector<HangingId>& hangings,
                   const Zhang1dState& state, const std::vector<bool>& use = {});

}  // namespace plumb
