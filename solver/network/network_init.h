// SPDX-License-Identifier: Apache-2.0
// Initial values for the network bundle: every camera calibrated alone by the 1D method
// (solver/zhang1d/zhang1d.h), which also reconstructs the string in that camera's frame (metric:
// the bead spacing is known); relative poses of camera pairs by absolute orientation of their
// reconstructions over shared instants; poses chained over a maximum spanning tree of the
// camera-overlap graph; fixed points and per-instant directions from the posed cameras.
//
// The result is a BundleProblem in the frame of the root camera of the tree (the gauge).
// Thread-compatible; the per-camera solves run on `num_threads` threads.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "solver/dataset.h"
#include "solver/network/network_bundle.h"
#include "solver/network/network_failure.h"
#include "solver/rigid3.h"
#include "solver/status.h"
#include "solver/zhang1d/zhang1d.h"

namespace plumb {

struct NetworkInitOptions {
  // The single-camera solver's options (distortion model, skew, robust loss, ...).
  Zhang1dOptions zhang;
  // Instants given to each single-camera solve, at most (0 = all). The joint bundle uses every
  // instant; the initial values need far fewer. The same instants are chosen for every camera
  // where possible, so that their reconstructions overlap.
  int max_instants_per_camera = 200;
  // Gross outliers would mislead the single-camera starts, so they use only instants whose
  // beads (three or more) lie on an image line: a bead farther from the line through the others
  // than max(min, ratio x the camera's median such distance) pixels marks the instant. Instants
  // with two beads cannot be checked and are used only when too few checked ones remain.
  double collinearity_min_px = 2.0;
  double collinearity_ratio = 6.0;
  int min_checked_instants = 40;
  // An edge of the overlap graph needs this many instants reconstructed by both cameras ...
  int min_shared_instants = 8;
  // ... whose directions span more than a line: second singular value of the 3xN direction
  // matrix over the first.
  double min_direction_spread = 0.02;
  // Instants whose reconstructions disagree by more than this many times the median
  // disagreement (and 1 cm) are left out of the pair's alignment.
  double alignment_outlier_ratio = 4.0;
  int num_threads = 0;  // 0 = the machine's hardware threads.
  std::function<void(const std::string&)> progress;

  Status Check() const;
};

// What the single-camera solve gave for one camera.
struct CameraInit {
  bool calibrated = false;  // The 1D solve succeeded.
  std::string message;      // Its summary or the reason it failed.
  // Why it failed (kNone when calibrated): kPlanarSwing, kCameraUndetermined (any other reason
  // the 1D method gave) or the kind of the error it returned.
  NetworkFailureKind failure = NetworkFailureKind::kNone;
  CameraIntrinsics intrinsics;
  std::vector<HangingId> hangings;                   // Hangings the camera reconstructed.
  std::vector<Eigen::Vector3d> fixed_points_in_cam;  // Parallel to `hangings`.
  std::vector<InstantId> instants;                   // Reconstructed instants ...
  std::vector<Eigen::Vector3d> directions_in_cam;    // ... and their directions.
  double rms_px = 0.0;
  int num_instants_seen = 0;  // Instants with at least one bead of this camera.
};

// One edge of the overlap graph.
struct OverlapEdge {
  int camera_a = 0;
  int camera_b = 0;
  int shared_instants = 0;   // Reconstructed by both.
  int aligned_instants = 0;  // Used in the alignment after outlier removal.
  double direction_spread = 0.0;
  Rigid3d b_from_a;    // cam_b_from_cam_a.
  double rms_m = 0.0;  // Of the aligned bead positions.
  bool usable = false;
  double weight = 0.0;  // Strength for the spanning tree (0 when not usable).
};

struct NetworkInitSummary {
  bool success = false;
  int iterations = 0;  // Single-camera solves run.
  double final_cost = 0.0;
  std::string message;
};

struct NetworkInitResult {
  std::vector<CameraInit> cameras;  // Indexed like the rig.
  std::vector<OverlapEdge> edges;   // Every pair with a shared reconstructed instant.
  int root = -1;                    // Gauge camera (largest component, strongest links).
  std::vector<int> parent;          // Spanning-tree parent, -1 for the root and the unposed.
  std::vector<bool> posed;          // In the root's component of the tree.
  // Initial bundle problem in the root camera's frame: posed cameras active, every instant
  // seen by a posed camera with an initial direction.
  BundleProblem problem;
  std::vector<std::string> warnings;
  NetworkInitSummary summary;
};

// FailedPrecondition when no camera could be calibrated alone (the message gathers the
// cameras' reasons): kPlanarSwing when a camera failed because the string swung in one plane,
// else kNoCameraStarted. A dataset a camera's 1D input cannot be built from fails with that
// camera's index.
NetworkStatusOr<NetworkInitResult> InitializeNetwork(const Dataset& dataset,
                                                     const NetworkInitOptions& options);

// Directions of the given instants (indices into problem->instants) re-estimated from the
// posed active cameras and the current fixed points: for each bead the ray from the camera
// centre, and the unit direction whose bead positions lie closest to the rays (linear least
// squares). Instants no active camera sees, and free wand instants, are left unchanged.
void EstimateDirectionsFromRays(BundleProblem* problem);

// Pose and intrinsics of a camera from 2D-3D correspondences (DLT on >= 6 non-coplanar
// points, RQ decomposition into K [R | t], distortion 0), for cameras whose 1D solve failed
// but which saw instants that the posed cameras reconstructed. FailedPrecondition when the
// points are too few or (nearly) coplanar or the decomposition is not a real camera.
StatusOr<BundleCamera> ResectCamera(const std::vector<Eigen::Vector3d>& points_in_world,
                                    const std::vector<Eigen::Vector2d>& pixels);

}  // namespace plumb
