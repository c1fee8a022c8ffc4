// SPDX-License-Identifier: Apache-2.0
// The maximum-likelihood problem shared by every known-target calibration: one or more cameras
// observe the points of a rigid target (a chessboard, a surveyed 3D object) in one or more
// placements. It is (2.17) for a 3D object, (2.29) for a plane and (2.30) for a stereo pair.
//
// Frames: a point X of the target (target frame, metres) in placement i, seen by camera c, is at
//   x_cam = cam_from_ref[c] * ref_from_target[i] * X
// where `ref` is the gauge: a camera whose pose is fixed at the identity (plane, stereo) or a
// placement whose pose is fixed at the identity (a surveyed target). Pixels follow OpenCV.
//
// Stages: RefineTargetBundle (Levenberg-Marquardt in Ceres, rotations as unit quaternions on
// ceres::EigenQuaternionManifold), ComputeTargetCovariance (J^T J of the free parameters,
// inverted, times sigma^2), EstimateDistortionLinear (the linear least squares 2.28 extended to
// the estimated OpenCV coefficients); the distortion model is chosen by
// solver/distortion_selection.h, as in the 1D path. Thread-compatible.
#pragma once

#include <Eigen/Core>
#include <array>
#include <string>
#include <vector>

#include "solver/camera_model.h"
#include "solver/distortion_selection.h"
#include "solver/intrinsics_covariance.h"
#include "solver/rigid3.h"
#include "solver/status.h"

namespace plumb {

struct TargetObservation {
  int camera = 0;     // Index into TargetBundleProblem::cameras.
  int placement = 0;  // Index into TargetBundleProblem::ref_from_target.
  int point = 0;      // Index into TargetBundleProblem::target_points.
  Eigen::Vector2d uv{0.0, 0.0};
};

struct TargetCamera {
  CameraIntrinsics intrinsics;
  Rigid3d cam_from_ref;
  bool pose_fixed = false;   // The gauge camera.
  bool fix_skew = true;      // Hold the skew at its value (0 for rectangular pixels).
  DistortionSet estimate{};  // Coefficients estimated; the others are held at their value.
};

struct TargetBundleProblem {
  std::vector<Eigen::Vector3d> target_points;  // Target frame, metres.
  std::vector<TargetCamera> cameras;
  std::vector<Rigid3d> ref_from_target;  // Per placement.
  std::vector<bool> placement_fixed;     // Per placement: the gauge placement.
  std::vector<TargetObservation> observations;

  // Indices in range, finite values, exactly one gauge (a fixed camera or a fixed placement).
  Status Check() const;
  // Free parameters: intrinsics, estimated distortion and non-fixed poses of the cameras and
  // placements that have observations.
  int NumFreeParameters() const;
};

struct TargetBundleOptions {
  int max_iterations = 100;
  // Those of the 1D path. A relative cost change of 1e-14 is below the rounding of a sum of
  // hundreds of squares: LM then rejects rounding-level steps until max_iterations.
  double function_tolerance = 1e-12;
  double gradient_tolerance = 1e-14;
  double parameter_tolerance = 1e-12;
  int num_threads = 1;

  Status Check() const;
};

struct TargetBundleSummary {
  bool success = false;
  int iterations = 0;
  double initial_cost = 0.0;  // 0.5 sum r^2, px^2.
  double final_cost = 0.0;
  std::string message;
};

// Refines the free parameters of `problem` in place. InvalidArgument for a malformed problem;
// otherwise a summary whose success says whether Ceres found a usable solution.
StatusOr<TargetBundleSummary> RefineTargetBundle(TargetBundleProblem* problem,
                                                 const TargetBundleOptions& options = {});

// Reprojection statistics at the current state.
struct TargetResiduals {
  double sum_squared = 0.0;  // Sum of squared residuals, px^2.
  double rms_px = 0.0;       // RMS per point: sqrt(mean(dx^2 + dy^2)) (px).
  std::vector<double> camera_rms_px;
  std::vector<double> placement_rms_px;
  int num_observations = 0;
  int num_behind = 0;  // Points not in front of their camera (not in the sums).
};
TargetResiduals ComputeTargetResiduals(const TargetBundleProblem& problem);

// The noise estimated from the residuals: sqrt(sum r^2 / (2 m - n)) for m points and n free
// parameters (NaN without redundancy).
double EstimateNoiseSigma(const TargetBundleProblem& problem);

struct TargetCovarianceOptions {
  double sigma_px = 0.0;  // Pixel noise per coordinate; 0 = EstimateNoiseSigma.
  // Refuse when the Jacobi-scaled information has an eigenvalue below this fraction of the
  // largest: a parameter combination the data do not determine.
  double min_reciprocal_condition = 1e-12;
};

struct TargetCovariance {
  // Per camera: the covariance of its intrinsics and distortion (zero where held fixed), and
  // the 6x6 covariance of its pose [small rotation on the left of R_cam_from_ref (rad),
  // t_cam_from_ref (m)] (zero for the gauge).
  std::vector<IntrinsicsCovariance> cameras;
  std::vector<Eigen::Matrix<double, 6, 6>> pose_covariance;
  double sigma_px = 0.0;
  double reciprocal_condition = 0.0;
  int num_residuals = 0;
  int num_parameters = 0;
};

// FailedPrecondition naming the weakest parameter when the information is singular.
StatusOr<TargetCovariance> ComputeTargetCovariance(const TargetBundleProblem& problem,
                                                   const TargetCovarianceOptions& options = {});

// Linear least squares for the estimated distortion coefficients of camera `camera` with every
// other parameter held (2.28, extended from k1 k2 to any subset of k1 k2 p1 p2 k3): the
// distorted pixel minus the ideal one is linear in the coefficients. Sets them in the problem.
// FailedPrecondition when the system is rank deficient.
Status EstimateDistortionLinear(TargetBundleProblem* problem, int camera);

// One fit of a target problem with one distortion model (the plane and 3D-target paths fit each
// model of the selection's ladder this way).
struct TargetModelFit {
  TargetBundleProblem problem;
  TargetBundleSummary summary;
  Status status;  // Not OK when a stage of the fit failed (then `summary` is not meaningful).

  // What the distortion selection needs: success, sum of squares and noise of the fit.
  DistortionFit ForSelection() const;
};

// One distortion model fitted from a linear start, every camera (2.4.7 steps 5-6; 2.3.4
// likewise): a pinhole refinement (the linear start ignores the distortion), the linear
// distortion (2.28) at that estimate, the full refinement (2.29, 2.17). With `refine` false only
// the linear distortion, and `summary.message` = `no_refine_message`.
TargetModelFit FitTargetModel(TargetBundleProblem start, const DistortionSet& estimate, bool refine,
                              const TargetBundleOptions& options,
                              const std::string& no_refine_message);

// The distortion model of a target calibration, fitted. With `select` (and `refine`): every
// model of DistortionLadder(largest) fitted, the smallest that no larger one beats by the
// likelihood-ratio test at `test_level` kept (solver/distortion_selection.h); otherwise
// `largest` itself.
struct TargetModelChoice {
  TargetModelFit fit;
  std::string selection;  // The selection's verdict, or "fixed by the options".
  std::vector<DistortionCandidate> candidates;  // Of the selection; empty without one.
};
// FailedPrecondition (the verdict) when no model of the selection calibrated; the fit's error
// when the fixed model's fit failed.
StatusOr<TargetModelChoice> ChooseTargetModel(const TargetBundleProblem& start,
                                              const DistortionSet& largest, bool select,
                                              double test_level, bool refine,
                                              const TargetBundleOptions& options,
                                              const std::string& no_refine_message);

}  // namespace plumb
