// SPDX-License-Identifier: Apache-2.0
// The world frame from the bundle's fixed points, directions and first camera.
#include "solver/network/world_frame.h"

#include <Eigen/Cholesky>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <sstream>

#include "solver/math/constants.h"
#include "solver/math/geometry.h"
#include "solver/math/statistics.h"
#include "solver/network/network_failure.h"

namespace plumb {
namespace {

// One run of three consecutive instants: the middle direction, d x d' and d x d''.
struct SwingTriple {
  Eigen::Vector3d d, d_cross_rate, d_cross_acceleration;
};

}  // namespace

StatusOr<SwingGravity> EstimateGravityFromSwing(const BundleProblem& problem,
                                                const std::vector<char>& instant_seen,
                                                int min_triples, double max_gap_s) {
  std::vector<int> timed;
  for (size_t i = 0; i < problem.instants.size(); ++i) {
    if (problem.instants[i].time_ns < 0) continue;
    if (!instant_seen.empty() && !instant_seen[i]) continue;
    timed.push_back(static_cast<int>(i));
  }
  std::sort(timed.begin(), timed.end(), [&](int a, int b) {
    return problem.instants[a].time_ns < problem.instants[b].time_ns;
  });
  std::vector<SwingTriple> triples;
  for (size_t k = 1; k + 1 < timed.size(); ++k) {
    const BundleInstant& a = problem.instants[timed[k - 1]];
    const BundleInstant& b = problem.instants[timed[k]];
    const BundleInstant& c = problem.instants[timed[k + 1]];
    if (a.hanging != b.hanging || b.hanging != c.hanging) continue;
    const double h1 = 1e-9 * static_cast<double>(b.time_ns - a.time_ns);
    const double h2 = 1e-9 * static_cast<double>(c.time_ns - b.time_ns);
    if (!(h1 > 0.0 && h2 > 0.0 && h1 <= max_gap_s && h2 <= max_gap_s)) continue;
    if (std::max(h1, h2) > 2.0 * std::min(h1, h2)) continue;  // A dropped instant on one side.
    const Eigen::Vector3d rate = (c.direction - a.direction) / (h1 + h2);
    const Eigen::Vector3d acceleration =
        2.0 * ((c.direction - b.direction) / h2 - (b.direction - a.direction) / h1) / (h1 + h2);
    triples.push_back({b.direction, b.direction.cross(rate), b.direction.cross(acceleration)});
  }
  if (static_cast<int>(triples.size()) < min_triples) {
    return FailedPrecondition("swing dynamics: " + std::to_string(triples.size()) +
                              " runs of three timed consecutive instants, need " +
                              std::to_string(min_triples));
  }
  // d x d'' = [d]x G - c (d x d'), unknowns (G, c); trimmed least squares.
  std::vector<char> use(triples.size(), 1);
  Eigen::Vector4d x = Eigen::Vector4d::Zero();
  Eigen::Matrix4d normal = Eigen::Matrix4d::Zero();
  double sigma2 = 0.0;
  int used = 0;
  for (int round = 0; round < 4; ++round) {
    normal.setZero();
    Eigen::Vector4d rhs = Eigen::Vector4d::Zero();
    used = 0;
    for (size_t k = 0; k < triples.size(); ++k) {
      if (!use[k]) continue;
      Eigen::Matrix<double, 3, 4> a;
      a.leftCols<3>() = CrossProductMatrix(triples[k].d);
      a.col(3) = -triples[k].d_cross_rate;
      normal += a.transpose() * a;
      rhs += a.transpose() * triples[k].d_cross_acceleration;
      ++used;
    }
    Eigen::LDLT<Eigen::Matrix4d> ldlt(normal);
    const Eigen::Vector4d diag = ldlt.vectorD();
    if (ldlt.info() != Eigen::Success || !(diag.minCoeff() > 1e-12 * diag.maxCoeff())) {
      return FailedPrecondition("swing dynamics: the motion does not determine gravity");
    }
    x = ldlt.solve(rhs);
    std::vector<double> residuals(triples.size(), 0.0);
    std::vector<double> inlier_residuals;
    double sum2 = 0.0;
    for (size_t k = 0; k < triples.size(); ++k) {
      Eigen::Matrix<double, 3, 4> a;
      a.leftCols<3>() = CrossProductMatrix(triples[k].d);
      a.col(3) = -triples[k].d_cross_rate;
      residuals[k] = (a * x - triples[k].d_cross_acceleration).norm();
      if (use[k]) {
        inlier_residuals.push_back(residuals[k]);
        sum2 += residuals[k] * residuals[k];
      }
    }
    sigma2 = sum2 / std::max(1, 2 * used - 4);  // Two informative components per triple.
    const double median = UpperMedian(std::move(inlier_residuals));
    // |r| of a 2-D Gaussian residual has median 1.177 s; refuse beyond ~3.5 s (pushes).
    const double threshold = 3.5 * median / 1.177;
    bool changed = false;
    for (size_t k = 0; k < triples.size(); ++k) {
      const char keep = residuals[k] <= threshold ? 1 : 0;
      changed |= keep != use[k];
      use[k] = keep;
    }
    if (!changed) break;
  }
  const Eigen::Vector3d g = x.head<3>();
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const SwingTriple& t : triples) mean += t.d;
  if (!(g.norm() > 0.0) || g.normalized().dot(mean.normalized()) < std::cos(0.35)) {
    return FailedPrecondition(
        "swing dynamics: the gravity they give is not along the hanging string (not a pendulum "
        "swing?)");
  }
  if (used < min_triples) {
    return FailedPrecondition("swing dynamics: too few consistent instants (" +
                              std::to_string(used) + ")");
  }
  SwingGravity out;
  out.up = -g.normalized();
  out.damping_per_s = x[3];
  out.num_triples = used;
  const Eigen::Matrix4d covariance = sigma2 * normal.inverse();
  const Eigen::Matrix3d tangent =
      (Eigen::Matrix3d::Identity() - out.up * out.up.transpose()) / g.norm();
  out.tilt_stddev_rad =
      std::sqrt(std::max(0.0, (tangent * covariance.topLeftCorner<3, 3>() * tangent).trace()));
  return out;
}

namespace {

// A free wand alone: the world frame is the first camera's.
WorldFrame CameraWorldFrame(const BundleProblem& problem, int first_camera,
                            const std::vector<std::string>& camera_names) {
  WorldFrame frame;
  const Rigid3d& cam = problem.cameras[first_camera].cam_from_world;
  frame.world_from_bundle = cam;
  frame.up_in_bundle = cam.rotation.conjugate() * Eigen::Vector3d(0.0, -1.0, 0.0);
  frame.origin_hanging = -1;
  frame.x_camera = first_camera;
  frame.camera_frame = true;
  frame.description = "right-handed, metres; the frame of camera " +
                      QuotedCameraName(camera_names, first_camera) +
                      " (origin at its centre, +X right, +Y down, +Z along its optical axis): a "
                      "free wand shows neither gravity nor a fixed point; add a hanging with a "
                      "fixed point to the dataset for a floor-aligned frame";
  return frame;
}

}  // namespace

StatusOr<WorldFrame> ComputeWorldFrame(const BundleProblem& problem, int first_camera,
                                       const std::vector<std::string>& camera_names) {
  const int nc = static_cast<int>(problem.cameras.size());
  if (first_camera < 0 || first_camera >= nc || !problem.cameras[first_camera].active) {
    return InvalidArgument("world frame: camera " + std::to_string(first_camera) +
                           " is not an active camera");
  }
  // Observed instants and hangings (those with a fixed point: a free wand's instants show
  // neither gravity nor a fixed point).
  std::vector<char> instant_seen = problem.ObservedInstants();
  const bool any_wand = problem.AnyFree();
  for (size_t i = 0; i < problem.instants.size(); ++i) {
    if (problem.InstantIsFree(static_cast<int>(i))) instant_seen[i] = 0;
  }
  std::vector<char> hanging_seen(problem.fixed_points.size(), 0);
  for (size_t i = 0; i < problem.instants.size(); ++i) {
    if (instant_seen[i]) hanging_seen[problem.instants[i].hanging] = 1;
  }
  if (any_wand && std::find(hanging_seen.begin(), hanging_seen.end(), 1) == hanging_seen.end()) {
    return CameraWorldFrame(problem, first_camera, camera_names);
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
  Eigen::Vector3d z = -mean.normalized();
  if (StatusOr<SwingGravity> swing = EstimateGravityFromSwing(problem, instant_seen); swing.ok()) {
    z = swing->up;
    frame.from_dynamics = true;
    frame.num_dynamics_triples = swing->num_triples;
    frame.dynamics_tilt_stddev_rad = swing->tilt_stddev_rad;
  }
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
  const std::string name = QuotedCameraName(camera_names, first_camera);
  std::string hanging = std::to_string(frame.origin_hanging);
  if (frame.origin_hanging < static_cast<int>(problem.hanging_ids.size())) {
    hanging = std::to_string(problem.hanging_ids[frame.origin_hanging].value());
  }
  std::ostringstream os;
  os << "right-handed, metres; origin at the fixed point of hanging " << hanging
     << "; +Z against gravity (";
  if (frame.from_dynamics) {
    os << "from the swing's pendulum dynamics over " << frame.num_dynamics_triples
       << " runs of three timed instants, tilt sd " << frame.dynamics_tilt_stddev_rad * 180.0 / kPi
       << " deg";
  } else {
    os << "the mean string direction over " << frame.num_directions
       << " instants, the swing's equilibrium, points along -Z";
  }
  os << "); +X horizontal towards the "
     << (frame.x_fallback ? "optical axis of camera " : "centre of camera ") << name
     << "; +Y = Z x X";
  frame.description = os.str();
  return frame;
}

// NOLINTNEXTLINE(performance-unnecessary-value-param): a copy on purpose (see the header).
void TransformBundleProblem(Rigid3d to_from_bundle, BundleProblem* problem) {
  const Rigid3d bundle_from_to = to_from_bundle.Inverse();
  for (BundleCamera& cam : problem->cameras) {
    cam.cam_from_world = cam.cam_from_world * bundle_from_to;
    cam.cam_from_world.rotation.normalize();
  }
  for (Eigen::Vector3d& fp : problem->fixed_points) fp = to_from_bundle * fp;
  for (BundleInstant& in : problem->instants) {
    in.origin = to_from_bundle * in.origin;
    in.direction = (to_from_bundle.rotation * in.direction).normalized();
    in.velocity = to_from_bundle.rotation * in.velocity;
    in.acceleration = to_from_bundle.rotation * in.acceleration;
    in.origin_velocity = to_from_bundle.rotation * in.origin_velocity;
    in.origin_acceleration = to_from_bundle.rotation * in.origin_acceleration;
  }
}

}  // namespace plumb
