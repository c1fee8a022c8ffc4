// SPDX-License-Identifier: Apache-2.0
// The joint bundle adjustment of a camera network: every camera's intrinsics, distortion and
// pose, one fixed point per hanging and one string direction per instant, fitted to every
// detected bead, with a robust first pass and iterative outlier rejection (Ceres, Schur
// elimination of the per-instant direction blocks).
//
// Time (the continuous-time model, BundleProblem::continuous_time). Free-running cameras see the
// swinging string at their own times: an observation of camera c in a frame stamped time_ns with
// the bead on image row v happened at t = time_ns + delta_c + l_c v (delta_c the camera's clock
// offset, l_c its rolling shutter's line delay) on the clock of the gauge camera (delta = 0).
// Instant i keeps its direction d_i at a fixed reference time T_i, and the direction at t is
// normalize(d_i + w_i tau + alpha_i tau^2 / 2), tau = t - T_i, where w_i and alpha_i (the
// direction's velocity and acceleration) are held constant during one Ceres solve and refitted
// between solves from the neighbouring instants of the same hanging (FitInstantMotion): with a
// free velocity per instant the offsets would be unobservable. Each residual still touches one
// direction block (the Schur structure stays); each camera gains one [delta, l] block.
//
// Free wand (BundleProblem::free_hangings): in a hanging whose string is a hand-held wand, not a
// string swinging from a fixed point, each instant has its own origin (the wand's point at
// distance 0) and direction; the bead positions are origin + d_k direction. The instant's origin
// and direction are one parameter block (3 + 2 degrees of freedom), eliminated by the Schur
// complement like a direction. Under the continuous-time model the origin moves like the
// direction: the origin at t is o_i + v_i tau + a_i tau^2 / 2, the origin's velocity v_i and
// acceleration a_i held during a solve and refitted with the direction's from the neighbouring
// instants of the same hanging, so that the wand's instants constrain the offsets too.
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
  int64_t time_ns = -1;      // The camera's stamp of its frame, -1 when unknown.
};

struct BundleCamera {
  CameraIntrinsics intrinsics;
  Rigid3d cam_from_world;  // cam_from_bundle (see the file comment).
  bool active = true;      // False: not part of the bundle (its observations are ignored).
  // Continuous-time model (see the file comment): clock offset delta and line delay l, ns and
  // ns per row, and whether the bundle estimates them (else they are held).
  double time_offset_ns = 0.0;
  double line_delay_ns = 0.0;
  bool estimate_time_offset = false;
  bool estimate_line_delay = false;
};

struct BundleInstant {
  InstantId id{0};
  int hanging = 0;                            // Index into BundleProblem::fixed_points.
  Eigen::Vector3d direction{0.0, 0.0, -1.0};  // Unit, along the string, bundle frame.
  // Free wand only: the wand's point at distance 0 (bundle frame, metres); unused otherwise.
  Eigen::Vector3d origin{0.0, 0.0, 0.0};
  int64_t time_ns = -1;  // When the instant was seen (earliest camera stamp), -1 if unknown.
  // Continuous-time model: `direction` is the direction at reference_time_ns (-1: the instant has
  // no time; its observations are taken at that direction), velocity and acceleration its
  // derivatives, 1/s and 1/s^2 (zero: the instant is treated as static).
  int64_t reference_time_ns = -1;
  Eigen::Vector3d velocity{0.0, 0.0, 0.0};
  Eigen::Vector3d acceleration{0.0, 0.0, 0.0};
  // Continuous-time model, free wand only: the origin's velocity and acceleration, m/s and
  // m/s^2 (`origin` is at reference_time_ns).
  Eigen::Vector3d origin_velocity{0.0, 0.0, 0.0};
  Eigen::Vector3d origin_acceleration{0.0, 0.0, 0.0};

  // velocity, acceleration, origin_velocity, origin_acceleration: the motion layout of
  // NetworkTimedViewCost (network_bead_cost.h).
  std::array<double, 12> Motion() const;
};

// The state of the bundle: parameters (updated in place by SolveNetworkBundle) and data.
struct BundleProblem {
  std::vector<double> bead_distances_m;
  std::vector<BundleCamera> cameras;
  std::vector<Eigen::Vector3d> fixed_points;  // One per hanging, bundle frame, metres.
  std::vector<HangingId> hanging_ids;         // The dataset's id of each hanging (optional).
  // Per hanging, 1 when it is a free wand (its fixed_points entry is unused); empty = none is.
  std::vector<char> free_hangings;
  std::vector<BundleInstant> instants;
  std::vector<BundleObservation> observations;
  // The continuous-time model is on (see the file comment); off, every observation of an instant
  // is taken at its `direction`.
  bool continuous_time = false;
  // The camera whose clock is the time reference (its offset held at 0), -1 when none.
  int time_reference_camera = -1;

  // Validates indices, finiteness and unit directions.
  Status Check() const;
  bool IsFree(int hanging) const {
    return hanging >= 0 && hanging < static_cast<int>(free_hangings.size()) &&
           free_hangings[hanging] != 0;
  }
  bool InstantIsFree(int instant) const { return IsFree(instants[instant].hanging); }
  bool AnyFree() const;   // Some hanging is a free wand.
  bool AnyFixed() const;  // Some hanging has a fixed point.
  // Where distance 0 of the string is at an instant: its hanging's fixed point, or for a free
  // wand the instant's origin.
  const Eigen::Vector3d& OriginOf(int instant) const {
    const BundleInstant& in = instants[instant];
    return IsFree(in.hanging) ? in.origin : fixed_points[in.hanging];
  }
  // Pixel residual (projection - observed) of one observation; false when the bead is behind
  // the camera or the camera is inactive.
  bool Residual(const BundleObservation& obs, Eigen::Vector2d* residual) const;
  // Per instant: 1 when an active camera has an inlier observation of it (it is reconstructed).
  std::vector<char> ObservedInstants() const;
  // Seconds from the instant's reference time to the observation (0 when the model is off or a
  // time is unknown).
  double ObservationDelay(const BundleObservation& obs) const;
  // The string direction at the observation's time (unit; the instant's direction when the
  // model is off).
  Eigen::Vector3d DirectionAt(const BundleObservation& obs) const;
  // Where distance 0 is at the observation's time: OriginOf, moved by a free wand's origin
  // motion under the continuous-time model; `d_tau` (optional) gets its derivative with respect
  // to the observation's delay, m/s (zero for a fixed point).
  Eigen::Vector3d OriginAt(const BundleObservation& obs, Eigen::Vector3d* d_tau = nullptr) const;
};

// Sets up the continuous-time model on a problem from the dataset's rig: on when at least two
// cameras have timestamps; every instant's reference time is the median of its cameras' stamps;
// the time reference is the gauge camera (the first stamped camera when the gauge has no
// stamps); the offset of every other stamped camera is estimated, the line delay of a rolling
// camera is held at its given value or estimated. Returns whether the model is on.
// InvalidArgument naming the camera for a rolling-shutter camera without timestamps, and for
// stamps that repeat or go backwards within a camera (naming the instants).
StatusOr<bool> SetUpContinuousTime(const Rig& rig, int gauge_camera, BundleProblem* problem);

// Fits every instant's velocity and acceleration from the directions (and a free wand's origins)
// of its neighbours in time in the same hanging (a least-squares polynomial of `degree` 2 or 3
// over `window` instants centred on it, the observed ones, none farther than max_gap_s from the
// next; a quadratic when fewer than 5 are in the window); an instant without such neighbours
// gets zeros (static). Returns how many instants got a motion. The velocity and acceleration
// are the polynomial's at the instant (a cubic's jerk is not kept).
int FitInstantMotion(int window, int degree, double max_gap_s, BundleProblem* problem);

// The data of a dataset laid out for the bundle: one BundleCamera per rig camera (identity pose,
// default intrinsics: the caller initialises them), hangings and instants in the order of their
// ids, directions straight down (-Z), fixed points at the origin, one observation per point,
// free_hangings from the rig's string motion.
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
  // Continuous-time model (BundleProblem::continuous_time): rounds of one least-squares solve
  // (at motion_function_tolerance, outliers flagged before it) and a refit of the instants'
  // motion (FitInstantMotion) are repeated until the next round would change no time offset by
  // more than time_tolerance_ns (predicted as each offset's Gauss-Newton step with the other
  // parameters held, at the refitted motion); then the least-squares passes with outlier
  // rejection; at most max_time_rounds rounds in all.
  int max_time_rounds = 5;
  double time_tolerance_ns = 1000.0;
  double motion_function_tolerance = 1e-6;
  int motion_window = 5;  // Instants per motion fit (odd, >= 3).
  // Degree of the motion fit, 2 or 3. The fitted velocity of a quadratic is off by O(h^2) of
  // the swing (h: the instants' spacing), which biases the offsets in proportion to them; a
  // cubic's by O(h^4). Noise-free offset bias, 5 cameras free running at 30 fps: 101.6 us RMS
  // with 2, 10.3 with 3 (network_bundle_benchmark --section time-z2 --z2-draws 0).
  int motion_degree = 3;
  double motion_max_gap_s = 0.05;  // Larger gaps between instants: no motion across them.
  // A camera's offset (line delay) is held when fewer than this many of its beads are at
  // instants with a motion (they alone constrain it).
  int min_timed_beads = 20;
  // Called after every iteration with a one-line progress message (nullptr: silent).
  std::function<void(const std::string&)> progress;

  Status Check(int num_cameras) const;
};

struct NetworkBundleSummary {
  bool success = false;
  // The last pass met Ceres' convergence criteria (false: it stopped at max_iterations, and the
  // state is not a minimum: CalibrateNetwork refuses it).
  bool converged = false;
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
  int time_rounds = 0;                // Continuous-time rounds (0: the model was off).
  int num_moving_instants = 0;        // Instants with a fitted motion in the last round.
  double seconds = 0.0;
  std::string message;
};

// Refines `problem` in place and flags outliers (BundleObservation::inlier). FailedPrecondition
// when the data cannot constrain the parameters (no observation, an inactive gauge camera),
// NotConverged when Ceres fails in the final pass.
StatusOr<NetworkBundleSummary> SolveNetworkBundle(const NetworkBundleOptions& options,
                                                  BundleProblem* problem);

}  // namespace plumb
