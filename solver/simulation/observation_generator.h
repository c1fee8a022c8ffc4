// SPDX-License-Identifier: Apache-2.0
// Turns a simulated scene into what a tracker would report: a plumb::Dataset of bead points with
// Gaussian pixel noise, optional gross outliers and missing beads, dropped frames removed, each
// point carrying the camera's reported timestamp; plus the truth of every point.
#pragma once

#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "solver/dataset.h"
#include "solver/simulation/scene.h"
#include "solver/status.h"

namespace plumb::sim {

struct ObservationOptions {
  // Standard deviation of the Gaussian noise added to each pixel coordinate, pixels.
  double noise_sigma_px = 0.0;
  // Fraction of the reported points replaced by a gross error (an outlier), in [0, 1).
  double outlier_fraction = 0.0;
  // An outlier is displaced from the true position by a distance drawn uniformly in
  // [outlier_min_px, outlier_max_px] in a random direction (kept inside the image).
  double outlier_min_px = 20.0;
  double outlier_max_px = 200.0;
  // Probability that a visible bead is not reported (occlusion by a hand, a missed detection).
  double missing_probability = 0.0;
  // Beads whose centre lies nearer than this to the image border are not reported, pixels.
  double border_margin_px = 0.0;
  // Also report beads outside the image, beyond the distortion's valid radius excepted, and
  // beads hidden by other beads (as the simulation of Zhang (2004), §2.5.7, does); never beads
  // behind a camera.
  bool include_invisible = false;
  // Skip the captures marked dropped (false: report them as if received).
  bool apply_drops = true;
  // Fill BeadPoint::time_ns with the camera's reported timestamp (else -1).
  bool include_time = true;
  uint64_t seed = 1;

  Status Check() const;
};

// The truth behind one reported point.
struct PointTruth {
  Eigen::Vector2d true_uv{0.0, 0.0};  // Exact projection of the bead centre.
  bool outlier = false;               // Replaced by a gross error.
  bool visible = true;  // Visible in the simulation (false only with include_invisible).
};

struct ObservationSummary {
  bool success = false;
  int64_t iterations = 0;   // Unused; 0.
  double final_cost = 0.0;  // RMS of (reported - true) over the inliers, pixels.
  std::string message;
  int num_points = 0;
  int num_outliers = 0;
  int num_missing = 0;  // Visible beads not reported (missing_probability, border margin).
  int num_dropped_captures = 0;
  std::vector<int> points_per_camera;
};

struct SimulatedObservations {
  Dataset dataset;                // Sorted by (hanging, instant, camera, bead).
  std::vector<PointTruth> truth;  // Parallel to dataset.points.
  ObservationSummary summary;
};

StatusOr<SimulatedObservations> MakeObservations(const SimulatedScene& scene,
                                                 const ObservationOptions& options);

}  // namespace plumb::sim
