// SPDX-License-Identifier: Apache-2.0
// Continuous verification of a published calibration: bumped cameras. Whatever the cameras track
// after a calibration (the string left hanging, a later swing, a wand) is triangulated from the
// other cameras and reprojected into each camera; a camera whose residuals are systematically off
// (their median over a window of instants, against the noise the window shows and the
// systematic error a correct calibration leaves) is flagged, and its pose can be re-solved
// with the other cameras held as anchors.
//
// Usage (one thread; the daemon owns one PoseWatch per published calibration):
//   PLUMB_ASSIGN_OR_RETURN(PoseWatch watch, PoseWatch::Create(calibration, PoseWatchOptions{}));
//   for each instant: watch.AddInstant(points_of_that_instant);   // BeadPoint.camera indexes
//                                                                   // calibration.cameras
//   for (int c : watch.FlaggedCameras()) repaired = watch.RepairPose(c);
#pragma once

#include <Eigen/Core>
#include <deque>
#include <string>
#include <vector>

#include "solver/calibration.h"
#include "solver/dataset.h"
#include "solver/network/triangulation.h"
#include "solver/rigid3.h"
#include "solver/status.h"

namespace plumb {

struct PoseWatchOptions {
  // Instants whose residuals a camera's test uses (the latest ones).
  int window_instants = 60;
  // Beads of a camera in the window before it is tested at all.
  int min_beads = 30;
  // Probability that one test of one unmoved camera fails by chance (a chi-square test with 2
  // degrees of freedom of the median residual). A camera is flagged after `confirm_instants`
  // failed tests in a row, so a long run of an undisturbed room raises no alarm.
  double false_alarm_probability = 1e-9;
  int confirm_instants = 5;
  // The median residual a correct calibration still shows over a window, pixels: distortion
  // and pose errors whose effect depends on where the string is in the image (about 0.05-0.15 px
  // on a simulated room calibrated from 300 instants at 0.3 px noise). It enters the test's
  // variance next to the noise of the median. (The calibration's pose covariance is not used:
  // it is relative to the world frame, whose own uncertainty moves no bead between cameras.)
  double systematic_px = 0.1;
  // Floor of the pixel noise of a window (its residuals' MAD otherwise), pixels.
  double min_noise_px = 0.05;
  // Instants (the latest ones) RepairPose() fits the flagged camera's pose to.
  int repair_instants = 150;
  TriangulationOptions triangulation;

  Status Check() const;
};

// The state of one camera's test.
struct CameraWatch {
  bool flagged = false;
  InstantId flagged_at{-1};  // The instant whose test flagged it.
  int instants_seen = 0;     // Instants in which this camera saw a triangulable bead.
  int failed_in_a_row = 0;   // Consecutive failed tests.
  int num_beads = 0;         // Residuals in the current window.
  Eigen::Vector2d median_residual_px{0, 0};  // Observed minus reprojected, pixels.
  double noise_px = 0.0;                     // Robust sigma of the window's residuals.
  double statistic = 0.0;                    // Chi-square(2) of the median residual.
  double threshold = 0.0;                    // Its limit at false_alarm_probability.
  std::string reason;                        // Why it is flagged, in words; empty when not.
};

// A re-solved pose of a flagged camera, the other (unflagged, calibrated) cameras held fixed.
struct PoseRepair {
  int camera = -1;
  Rigid3d cam_from_world;
  // [small rotation on the left of R_cam_from_world (rad), t_cam_from_world (m)], 6x6, as
  // CameraCalibration::pose_covariance.
  Eigen::Matrix<double, 6, 6> pose_covariance = Eigen::Matrix<double, 6, 6>::Zero();
  double rms_px = 0.0;
  int num_beads = 0;
  double rotation_change_deg = 0.0;  // From the published pose.
  double center_change_m = 0.0;
  std::string message;
};

class PoseWatch {
 public:
  // FailedPrecondition when fewer than three cameras are calibrated (a camera's test needs two
  // others to triangulate from).
  static StatusOr<PoseWatch> Create(const Calibration& calibration,
                                    const PoseWatchOptions& options);

  // The beads of one instant (any cameras, any beads; BeadPoint::camera indexes the
  // calibration's cameras). Triangulates each bead seen by enough cameras and tests every
  // camera. When the worst camera's tests have failed `confirm_instants` times in a row, the
  // moved camera is isolated: the camera whose removal as an anchor leaves the fewest others
  // failing (then the smallest sum of their statistics) is flagged once its own test fails
  // too (until then nobody is). A moved camera biases the beads it helps to triangulate, so a
  // partner that shares beads with it can fail worse; without the moved camera the partner
  // agrees again, and not the other way round.
  // A flagged camera no longer serves as an anchor and the others' windows are recomputed
  // without it. InvalidArgument for a camera index out of range or a non-finite pixel.
  Status AddInstant(const std::vector<BeadPoint>& points);

  const std::vector<CameraWatch>& cameras() const { return watch_; }
  std::vector<int> FlaggedCameras() const;

  // The pose of `camera` fitted to the latest `repair_instants` instants, the beads
  // triangulated from the anchors (Ceres, Huber loss at 3 sigma, covariance from the Jacobian
  // scaled by the residuals' noise). FailedPrecondition with too few beads.
  StatusOr<PoseRepair> RepairPose(int camera) const;

 private:
  struct Instant {
    InstantId id{0};
    std::vector<BeadPoint> points;
    // Per camera: its residuals (observed - reprojected) with the anchors of the time.
    std::vector<std::vector<Eigen::Vector2d>> residuals;
  };

  PoseWatch(const Calibration& calibration, const PoseWatchOptions& options);
  // The bead's world position triangulated from every usable camera except `skip` and
  // `also_skip` (-1: none).
  bool Triangulate(const std::vector<BeadPoint>& points, int bead, int skip, int also_skip,
                   Eigen::Vector3d* point_in_world) const;
  // `camera`'s residuals in `points`, the beads triangulated without it and `excluded`.
  std::vector<Eigen::Vector2d> Residuals(const std::vector<BeadPoint>& points, int camera,
                                         int excluded) const;
  void ComputeResiduals(Instant* instant) const;
  size_t WindowStart() const;
  // The median residual, noise and statistic of a window's residuals into `w`; false (and a
  // zero statistic) with fewer than min_beads residuals.
  bool Measure(const std::vector<Eigen::Vector2d>& residuals, CameraWatch* w) const;
  void TestCamera(int camera);
  // The camera to flag once `worst` is confirmed (see AddInstant) and the reason, or -1.
  int Isolate(int worst, std::string* why) const;

  PoseWatchOptions options_;
  std::vector<CameraCalibration> cameras_;
  std::vector<CameraWatch> watch_;
  std::deque<Instant> instants_;  // The latest max(window, repair) instants.
};

}  // namespace plumb
