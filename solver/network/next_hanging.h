// SPDX-License-Identifier: Apache-2.0
// Where to hang the string next: the information a swing from a candidate fixed point would add,
// predicted from the current estimate, over a grid of candidates on the plane of the existing
// fixed points (the ceiling), ranked by the camera-centre uncertainty that would remain.
//
// The prediction. A candidate's swing is the typical existing hanging's swing (its string
// directions, so the same amplitude, shape and number of instants) moved to the candidate point;
// every bead of it that projects into a camera's image through that camera's current estimate
// is an observation. The information of those observations (network_covariance.h: directions
// eliminated; the new fixed point's 3 coordinates eliminated too) is added to the current
// information, with the current noise level, and inverted. What remains is the covariance the
// calibration would report after that hanging, to first order.
//
// Frames: the inputs are in the bundle frame of the covariance (the gauge camera's); the
// candidates and the results are in the world frame given by `world_from_bundle` (+Z against
// gravity, so the ceiling plane is horizontal).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "solver/calibration.h"
#include "solver/network/network_bundle.h"
#include "solver/network/network_covariance.h"
#include "solver/rigid3.h"
#include "solver/status.h"

namespace plumb {

// What the ranking minimises: the mean, or the largest, camera-centre standard deviation.
enum class NextHangingMeasure { kMeanCenterStdDev, kMaxCenterStdDev };

struct NextHangingOptions {
  // Candidates on a grid_size x grid_size grid over the horizontal bounding box of the posed
  // camera centres and the fixed points, on the plane of the fixed points; the existing fixed
  // points are candidates too. Then `refinements` rounds of the 8 neighbours of each of the
  // best max_suggestions (spaced) at half the previous spacing. With the defaults 16 cameras
  // cost 74 candidates, 0.40-0.51 s of a whole CalibrateNetwork of 2.7-4.5 s for 750-3000
  // instants (network_bundle_benchmark --section speed, column "next s"; 2 loaded cores); the
  // cost grows with grid_size^2 and max_swing_instants, not with the data.
  int grid_size = 7;
  int refinements = 1;
  // A candidate is eligible when the string hanging at rest from it has every bead (the fixed
  // point excepted) inside the image of at least this many posed cameras (the cameras'
  // footprint on the ceiling).
  int min_cameras = 2;
  int max_suggestions = 3;
  // Suggestions are at least this far apart, metres; 0 = the length of the string (two
  // hangings closer than that swing through much the same volume).
  double min_separation_m = 0.0;
  // The predicted swing uses at most this many of the typical hanging's instants (a regular
  // subsample whose information is scaled to the full count); 0 = all.
  int max_swing_instants = 60;
  NextHangingMeasure rank_by = NextHangingMeasure::kMeanCenterStdDev;
  // A camera gains from a suggestion when its centre standard deviation drops by at least this
  // fraction of the largest drop among the cameras.
  double gaining_fraction = 0.5;
  int num_threads = 0;  // 0 = the machine's hardware threads.

  Status Check() const;
};

// What the stage reads: the estimate (bundle frame) and its covariance, the world frame, and the
// cameras' image sizes (width, height) and names, indexed like problem->cameras.
struct NextHangingInput {
  const BundleProblem* problem = nullptr;
  const NetworkCovariance* covariance = nullptr;
  Rigid3d world_from_bundle;
  std::vector<Eigen::Vector2i> image_sizes;
  std::vector<std::string> camera_names;
};

// One evaluated candidate.
struct CandidateHanging {
  Eigen::Vector3d fixed_point_world{0.0, 0.0, 0.0};
  double mean_center_stddev_m = 0.0;  // Predicted, after a hanging there.
  double max_center_stddev_m = 0.0;
  std::vector<double> center_stddev_m;  // Predicted, per camera (0: gauge or not posed).
  int num_cameras_seeing = 0;           // Cameras with a bead of the swing in their image.
  // Beads of the predicted swing in the cameras' images (of the subsample, times its weight).
  double num_observations = 0.0;
};

struct NextHangingSummary {
  bool success = false;
  int64_t iterations = 0;   // Candidates evaluated.
  double final_cost = 0.0;  // The best candidate's ranked measure, metres.
  std::string message;
  int num_grid_points = 0;     // Candidates: grid, existing fixed points and refinements.
  int num_swing_instants = 0;  // Instants of the predicted swing (before subsampling).
  double seconds = 0.0;
};

struct NextHangingResult {
  std::vector<SuggestedHanging> suggestions;    // Best first.
  std::vector<CandidateHanging> candidates;     // Every eligible candidate, best first.
  std::vector<double> current_center_stddev_m;  // Per camera (0: gauge or not posed).
  double current_mean_center_stddev_m = 0.0;
  double current_max_center_stddev_m = 0.0;
  NextHangingSummary summary;
};

// The centre standard deviation (sqrt of the trace of its 3x3 covariance, metres) of every
// camera under `covariance` (0 for the gauge and for cameras it does not cover); `problem` holds
// the poses it was evaluated at.
std::vector<double> CameraCenterStdDevs(const BundleProblem& problem,
                                        const NetworkCovariance& covariance);

// Evaluates the candidates and picks the suggestions. FailedPrecondition when there is nothing
// to predict from (no observed instant, no posed camera but the gauge, no eligible candidate);
// InvalidArgument for inputs that do not match (sizes, a null pointer).
StatusOr<NextHangingResult> SuggestNextHangings(const NextHangingInput& input,
                                                const NextHangingOptions& options);

// The prediction for one fixed point (world frame), eligible or not.
StatusOr<CandidateHanging> PredictHanging(const NextHangingInput& input,
                                          const Eigen::Vector3d& fixed_point_world,
                                          const NextHangingOptions& options);

}  // namespace plumb
