// SPDX-License-Identifier: Apache-2.0
// Triangulation of one 3D point from its pixels in several calibrated cameras: linear (DLT on
// undistorted rays) followed by a Gauss-Newton refinement of the pixel reprojection error.
#pragma once

#include <Eigen/Core>
#include <vector>

#include "solver/camera_model.h"
#include "solver/rigid3.h"
#include "solver/status.h"

namespace plumb {

// One view of the point: a calibrated camera and the pixel where it saw the point.
struct TriangulationView {
  const CameraIntrinsics* intrinsics = nullptr;  // Not owned; must outlive the call.
  Rigid3d cam_from_world;
  Eigen::Vector2d pixel{0, 0};
};

struct TriangulationOptions {
  // Refuse rays that are (nearly) parallel: the largest angle between the lines of any two
  // rays, degrees (0-90: rays of cameras facing each other through the point are parallel too).
  double min_triangulation_angle_deg = 1.0;
  // Gauss-Newton iterations on the reprojection error after the linear solution.
  int max_refinement_iterations = 10;

  Status Check() const;
};

struct TriangulatedPoint {
  Eigen::Vector3d point_in_world{0, 0, 0};
  double rms_px = 0.0;         // RMS reprojection error over the views.
  double max_angle_deg = 0.0;  // Largest angle between the lines of two rays, 0-90 degrees.
  int num_views = 0;
};

// Needs two views or more with the point in front of every camera. FailedPrecondition for too
// few views, parallel rays, a pixel that cannot be undistorted, or a point behind a camera.
StatusOr<TriangulatedPoint> TriangulatePoint(
    const std::vector<TriangulationView>& views,
    const TriangulationOptions& options = TriangulationOptions());

}  // namespace plumb
