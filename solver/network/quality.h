// SPDX-License-Identifier: Apache-2.0
// Quality of a network calibration: reprojection RMS per camera, bead spacing measured without
// the string model (free triangulation of every bead from all cameras that saw it), image
// coverage, degenerate-motion and weak-link checks, and weakly determined parameters per camera
// (where to hang the string next is solver/network/next_hanging.h).
#pragma once

#include <Eigen/Core>
#include <string>
#include <vector>

#include "solver/network/network_bundle.h"
#include "solver/network/network_covariance.h"
#include "solver/network/triangulation.h"
#include "solver/status.h"

namespace plumb {

struct QualityOptions {
  // Coverage grid per image (cells along width and height).
  int coverage_cols = 8;
  int coverage_rows = 6;
  // Warn when a camera's beads fill less than this fraction of the grid cells.
  double min_coverage = 0.35;
  // Warn when a camera saw fewer instants than this, or shares fewer with the other cameras.
  int min_instants = 30;
  int min_shared_instants = 30;
  // A parameter is "weak" when its standard deviation exceeds (units: px, relative, rad, m):
  double weak_focal_relative = 0.005;  // sd(fx) / fx
  double weak_principal_point_px = 3.0;
  double weak_distortion = 0.02;  // sd of k1, k2, k3; p1, p2 use a tenth of it
  double weak_rotation_rad = 1e-3;
  double weak_translation_m = 5e-3;
  // Degenerate motion: a hanging whose directions have a relative third singular value below
  // this swings in (nearly) one plane; below `min_second_spread` the string hardly moved.
  double min_planar_spread = 0.03;
  double min_second_spread = 0.03;
  TriangulationOptions triangulation;
  int num_threads = 0;  // Threads of the bead triangulation; 0 = the machine's hardware threads.

  Status Check() const;
};

struct BeadSpacingStats {
  int num_pairs = 0;               // Consecutive bead pairs triangulated at the same instant.
  double mean_error_mm = 0.0;      // Mean of (measured - known).
  double rms_error_mm = 0.0;       // RMS of (measured - known).
  double std_over_mean_pct = 0.0;  // Pooled std of measured/known, percent.
  double mean_relative_error_pct = 0.0;
  double mean_triangulation_rms_px = 0.0;
  int num_triangulated = 0;  // Beads triangulated.
  int num_failed = 0;        // Beads seen by >= 2 cameras that could not be triangulated.
};

// Triangulates every bead of every instant seen (inlier) by at least two active cameras and
// compares consecutive bead spacings with the known distances. num_pairs = 0 when no pair was
// measured (one camera, or cameras that never see a bead together). Runs on `num_threads`
// threads (0 = the machine's hardware threads).
BeadSpacingStats MeasureBeadSpacing(const BundleProblem& problem,
                                    const TriangulationOptions& options = TriangulationOptions(),
                                    int num_threads = 0);

// Fraction of the cells of a cols x rows grid over a width x height image holding a pixel.
double GridCoverage(const std::vector<Eigen::Vector2d>& pixels, int width, int height, int cols,
                    int rows);

struct CameraQuality {
  double rms_px = 0.0;
  int num_observations = 0;  // Inlier beads.
  int num_outliers = 0;
  int num_instants = 0;         // Instants with an inlier bead.
  int num_shared_instants = 0;  // Of those, seen by another active camera too.
  double coverage = 0.0;
  std::vector<std::string> weak_parameters;  // Names (fx, cx, k1, rx, ...).
  std::vector<std::string> warnings;
};

struct QualityReport {
  std::vector<CameraQuality> cameras;  // Indexed like the problem's cameras (empty = inactive).
  double rms_px = 0.0;
  BeadSpacingStats spacing;
  // Per hanging: singular values of the 3xN direction matrix over the largest.
  std::vector<Eigen::Vector3d> direction_spread;
  bool degenerate = false;  // Every hanging swung in one plane (or not at all).
  std::vector<std::string> warnings;
  // The camera whose weakly determined parameters weigh most (sum of sd / limit, plus the empty
  // fraction of its image); -1 when no camera has a weak parameter.
  int weakest_camera = -1;
};

// Per hanging: the singular values of the 3xN matrix of the string directions of the instants
// that an active camera saw (inlier), over the largest (1, in-plane spread, out-of-plane
// spread); zero for a hanging no active camera saw. A swing in one plane has a third value near
// 0; a string that hardly moved, a second one.
std::vector<Eigen::Vector3d> DirectionSpreads(const BundleProblem& problem);

// How many of camera c's beads (observations at instants of the problem) are inliers, and of how
// many.
struct CameraFit {
  int inliers = 0;
  int beads = 0;
};
CameraFit FitOfCamera(const BundleProblem& problem, int c);

// The first active camera other than `keep` (the gauge) of whose beads fewer than `min_fraction`
// are inliers after a bundle (none at all, or a pose or clock that fits only some of them: a
// camera posed from too little, whose parameters then rest on nothing), with the reason; -1 when
// every camera fits.
int PoorlyFittingCamera(const BundleProblem& problem, int keep, double min_fraction,
                        std::string* reason);

// `covariance` may be null (no weak-parameter analysis). `camera_names` (optional) name the
// cameras in messages; `image_sizes` (width, height) per camera are needed for coverage.
QualityReport AssessQuality(const BundleProblem& problem, const NetworkCovariance* covariance,
                            const std::vector<std::string>& camera_names,
                            const std::vector<Eigen::Vector2i>& image_sizes,
                            const QualityOptions& options = QualityOptions());

}  // namespace plumb
