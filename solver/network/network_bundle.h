// SPDX-License-Identifier: Apache-2.0
// The joint bundle adjustment of a camera network: every camera's intrinsics, distortion and
// pose, one fixed point per hanging and one string direction per instant, fitted to every
// detected bead, with a robust first pass and iterative outlier rejection (Ceres, Schur
// elimination of the per-instant direction blocks).
//
// Frames. The bundle works in a "bundle frame" of the caller's choice (usually the gauge
// camera's frame: its pose is the identity); `cam_from_world` below means cam_from_bundle. The
// gauge camera's pose is held fixed (it removes the 6 degrees of freedom of a rigid motion; the
// scale is fixed by the known bead distances).
#pragma once

#include <array>
#include <functional>
#include <string>
#include <vector>

#include "solver/camera_model.h"
#include "solver/dataset.h"
#include "solver/ids.h"
#include "solver/math/robust_loss.h"
#include "solver/rigid3.h"
#include "solver/status.h"

namespace plumb {

// Which parameters are estimated. The bundle, its covariance and the Cramér-Rao bound of the
// benchmark all use the same choice.
struct BundleParameterization {
  bool estimate_intrinsics = true;  // fx fy cx cy (false: every camera's K is held fixed).
  bool estimate_skew = false;       // Skew is held at its initial value (normally 0) when false.
  // k1 k2 p1 p2 k3; a coefficient not estimated is held at its initial value (normally 0).
  std::array<bool, 5> estimate_distortion{true, true, true, true, false};
  int gauge_camera = 0;  // Index of the camera whose pose is held fixed.

  // Number of estimated intrinsic + distortion parameters of one camera.
  int NumFreeCameraParams() const;
  Status Check(int num_cameras) const;
};

// One detected bead. Indices refer to the vectors of BundleProblem.
struct BundleObservation {
  int camera = 0;
  int instant = 0;
  int bead = 0;              // Index into BundleProblem::bead_distances_m.
  Eigen::Vector2d uv{0, 0};  // Pixels, OpenCV convention.
  bool inlier = true;        // Set by SolveNetworkBundle's outlier rejection.
  int point = -1;            // Index of the BeadPoint in the Dataset it came from, -1 if none.
};

struct BundleCamera {
  CameraIntrinsics intrinsics;
  Rigid3d cam_from_world;  // cam_from_bundle (see the file comment).
  bool active = true;      // False: not part of the bundle (its observations are ignored).
};

struct BundleInstant {
  InstantId id{0};
  int hanging = 0;                            // Index into BundleProblem::fixed_points.
  Eigen::Vector3d direction{0.0, 0.0, -1.0};  // Unit, along the string, bundle frame.
  int64_t time_ns = -1;  // When the instant was seen (earliest camera stamp), -1 if unknown.
};

// The state of the bundle: parameters (updated in place by SolveNetworkBundle) and data.
struct BundleProblem {
  std::vector<double> bead_distances_m;
  std::vector<BundleCamera> cameras;
  std::vector<Eigen::Vector3d> fixed_points;  // One per hanging, bundle frame, metres.
  std::vector<HangingId> hanging_ids;         // The dataset's id of each hanging (optional).
  std::vector<BundleInstant> instants;
  std::vector<BundleObservation> observations;

  // Validates indices, finiteness and unit directions.
  Status Check() const;
  // Pixel residual (projection - observed) of one observation; false when the bead is behind
  // the camera or the camera is inactive.
  bool Residual(const BundleObservation& obs, Eigen::Vector2d* residual) const;
  // Per instant: 1 when an active camera has an inlier observation of it (it is reconstructed).
  std::vector<char> ObservedInstants() const;
};

// The data of a dataset laid out for the bundle: one BundleCamera per rig camera (identity pose,
// default intrinsics: the caller initialises them), hangings and instants in the order of their
// ids, directions straight down (-Z), fixed points at the origin, one observation per point.
// Expects a dataset that passed Dataset::Check().
BundleProblem BundleProblemFromDataset(const Dataset& dataset);

enum class BundleLinearSolver {
  // Dense Schur while the reduced camera system is small (at most kMaxDenseSchurSize free
  // camera and fixed-point parameters, e.g. 40 cameras), sparse Schur beyond.
  kAuto,
  kSparseSchur,     // Exact Schur complement, sparse Cholesky of the reduced camera system.
  kDenseSchur,      // Same with a dense Cholesky (small networks).
  kIterativeSchur,  // Conjugate gradients on the reduced system, SCHUR_JACOBI preconditioner.
};

// Largest reduced camera system (free camera + fixed-point parameters) solved densely by kAuto.
constexpr int kMaxDenseSchurSize = 600;

struct NetworkBundleOptions {
  BundleParameterization parameterization;
  // Loss of the first (robust) pass, which tolerates gross outliers and a rough start. The
  // passes after it are plain least squares over the inliers, so that the final estimate is
  // the maximum-likelihood one under Gaussian pixel noise.
  RobustLoss loss = RobustLoss::kHuber;
  // Scale of the robust loss, pixels; 0 = automatic: twice the median residual at the start,
  // at least 1 px.
  double loss_scale_px = 0.0;
  // Outlier threshold on the residual length, in units of the robust noise estimate (median
  // residual / sqrt(2 ln 2)); 0 = automatic: sqrt(2 ln(2 N)) for N observations (about one
  // false rejection expected among Gaussian inliers), at least 4.
  double outlier_threshold_sigmas = 0.0;
  // Never reject a residual shorter than this, pixels (protects noiseless data).
  double min_outlier_threshold_px = 0.05;
  // Rejection is repeated until the inlier set no longer changes, at most this many times;
  // 0 = no rejection (one robust pass if `loss` is not kNone, nothing else).
  int max_outlier_rounds = 5;
  // Ceres settings of each pass. The least-squares passes stop when an iteration changes the
  // cost by less than `function_tolerance` (relative); near the optimum a relative change of
  // 1e-8 corresponds to parameter errors far below their standard deviations. The robust pass
  // only has to find the outliers and stops at `robust_function_tolerance`.
  int max_iterations = 100;
  double function_tolerance = 1e-8;
  double robust_function_tolerance = 1e-6;
  // The robust pass uses a regular subsample of at most this many instants (0 = all); the
  // least-squares passes always use every instant.
  int robust_max_instants = 500;
  // Levenberg-Marquardt starts with damping 1 / this (relative to the Jacobi-scaled diagonal).
  double initial_trust_region_radius = 1e8;
  double gradient_tolerance = 1e-12;
  double parameter_tolerance = 1e-10;
  // 16 cameras x 3000 instants: dense 0.38 s, sparse 0.42 s, iterative (SCHUR_JACOBI) 11 s of
  // linear solves per least-squares pass (network_bundle_benchmark --linear-solver).
  BundleLinearSolver linear_solver = BundleLinearSolver::kAuto;
  int num_threads = 0;  // 0 = the machine's hardware threads.
  // Called after every iteration with a one-line progress message (nullptr: silent).
  std::function<void(const std::string&)> progress;

  Status Check(int num_cameras) const;
};

struct NetworkBundleSummary {
  bool success = false;
  int iterations = 0;         // Ceres iterations over all passes.
  int passes = 0;             // Solver passes (robust pass + least-squares passes).
  double initial_cost = 0.0;  // 1/2 sum |r|^2 over the inliers at the start, px^2.
  double final_cost = 0.0;    // 1/2 sum |r|^2 over the final inliers, px^2.
  double rms_px = 0.0;        // sqrt(mean |r|^2) over the final inliers.
  double sigma_px = 0.0;      // Noise estimate per coordinate: sqrt(2 cost / (m - n)).
  int num_observations = 0;   // Observations used (active cameras, known instants).
  int num_inliers = 0;
  int num_outliers = 0;
  double outlier_threshold_px = 0.0;  // Final rejection threshold on |r|.
  int num_parameters = 0;             // Free parameters (tangent dimension), directions included.
  double seconds = 0.0;
  std::string message;
};

// Refines `problem` in place and flags outliers (BundleObservation::inlier). FailedPrecondition
// when the data cannot constrain the parameters (no observation, an inactive gauge camera),
// NotConverged when Ceres fails in the final pass.
StatusOr<NetworkBundleSummary> SolveNetworkBundle(const NetworkBundleOptions& options,
                                                  BundleProblem* problem);

}  // namespace plumb
