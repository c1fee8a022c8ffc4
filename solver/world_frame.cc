// SPDX-License-Identifier: Apache-2.0
// The world frame from the bundle's fixed points, directions and first camera.
#include "solver/world_frame.h"

#include <Eigen/Geometry>
#include <cmath>
#include <sstream>

namespace plumb {

StatusOr<WorldFrame> ComputeWorldFrame(const BundleProblem& problem, int first_camera,
                                       const std::vector<std::string>& camera_names) {
  const int nc = static_cast<int>(problem.cameras.size());
  if (first_camera < 0 || first_camera >= nc || !problem.cameras[first_camera].active) {
    return InvalidArgument("world frame: camera " + std::to_string(first_camera) +
                           " is not an active camera");
  }
  // Observed instants and hangings.
  std::vector<char> instant_seen(problem.instants.size(), 0);
  std::vector<char> hanging_seen(problem.fixed_points.size(), 0);
  for (const BundleObservation& o : problem.observations) {
    if (!o.inlier || !problem.cameras[o.camera].active) continue;
    instant_seen[o.instant] = 1;
    hanging_seen[problem.instants[o.instant].hanging] = 1;
  }
  WorldFrame frame;
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < problem.instants.size(); ++i) {
    if (!instant_seen[i]) continue;
    mean += problem.instants[i].direction;
    ++frame.num_directions;
  }
  if (frame.num_directions == 0 || !(mean.norm() > 1e-9 * frame.num_directions)) {
    return FailedPrecondition("world frame: no observed string direction defines the vertical");
  }
  frame.origin_hanging = -1;
  for (size_t h = 0; h < hanging_seen.size(); ++h) {
    if (hanging_seen[h]) {
      frame.origin_hanging = static_cast<int>(h);
      break;
    }
  }
  if (frame.origin_hanging < 0) return FailedPrecondition("world frame: no observed fixed point");
  const Eigen::Vector3d z = -mean.normalized();
  frame.up_in_bundle = z;
  const Eigen::Vector3d origin = problem.fixed_points[frame.origin_hanging];
  const Rigid3d& cam = problem.cameras[first_camera].cam_from_world;
  const Eigen::Vector3d centre = cam.Inverse().translation;
  Eigen::Vector3d v = centre - origin;
  Eigen::Vector3d x = v - v.dot(z) * z;
  if (x.norm() < 1e-6 * std::max(1.0, v.norm())) {
    // Straight above or below: follow the optical axis instead.
    frame.x_fallback = true;
    const Eigen::Vector3d axis = cam.rotation.conjugate() * Eigen::Vector3d::UnitZ();
    x = axis - axis.dot(z) * z;
    if (x.norm() < 1e-6) {
      x = (std::abs(z.x()) < 0.9 ? Eigen::Vector3d::UnitX() : Eigen::Vector3d::UnitY());
      x -= x.dot(z) * z;
    }
  }
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d world_from_bundle;
  world_from_bundle.row(0) = x;
  world_from_bundle.row(1) = y;
  world_from_bundle.row(2) = z;
  frame.world_from_bundle =
      Rigid3d(Eigen::Quaterniond(world_from_bundle).normalized(), -(world_from_bundle * origin));
  frame.x_camera = first_camera;
  const std::string name = first_camera < static_cast<int>(camera_names.size())
                               ? "'" + camera_names[first_camera] + "'"
                               : std::to_string(first_camera);
  std::string hanging = std::to_string(frame.origin_hanging);
  if (frame.origin_hanging < static_cast<int>(problem.hanging_ids.size())) {
    hanging = std::to_string(problem.hanging_ids[frame.origin_hanging].value());
  }
  std::ostringstream os;
  os << "right-handed, metres; origin at the fixed point of hanging " << hanging
     << "; +Z against gravity (the mean string direction over " << frame.num_directions
     << " instants, the swing's equilibrium, points along -Z); +X horizontal towards the "
     << (frame.x_fallback ? "optical axis of camera " : "centre of camera ") << name
     << "; +Y = Z x X";
  frame.description = os.str();
  return frame;
}

void TransformBundleProblem(Rigid3d to_from_bundle, BundleProblem* problem) {
  const Rigid3d bundle_from_to = to_from_bundle.Inverse();
  for (BundleCamera& cam : problem->cameras) {
    cam.cam_from_world = cam.cam_from_world * bundle_from_to;
    cam.cam_from_world.rotation.normalize();
  }
  for (Eigen::Vector3d& fp : problem->fixed_points) fp = to_from_bundle * fp;
  for (BundleInstant& in : problem->instants) {
    in.direction = (to_from_bundle.rotation * in.direction).normalized();
  }
}

}  // namespace plumb
