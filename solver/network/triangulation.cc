// SPDX-License-Identifier: Apache-2.0
// Multi-view triangulation: DLT on normalized rays, then Gauss-Newton on pixel residuals.
#include "solver/network/triangulation.h"

#include <ceres/jet.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>

#include "solver/math/constants.h"

namespace plumb {
namespace {

// Pixel residuals of all views and their Jacobian with respect to the point (autodiff jets).
double Residuals(const std::vector<TriangulationView>& views, const Eigen::Vector3d& point,
                 Eigen::VectorXd* residuals, Eigen::MatrixXd* jacobian, bool* in_front) {
  using Jet = ceres::Jet<double, 3>;
  const int n = static_cast<int>(views.size());
  residuals->resize(2 * n);
  jacobian->resize(2 * n, 3);
  *in_front = true;
  Jet x[3];
  for (int j = 0; j < 3; ++j) x[j] = Jet(point[j], j);
  for (int i = 0; i < n; ++i) {
    const TriangulationView& v = views[i];
    const Eigen::Matrix3d r = v.cam_from_world.RotationMatrix();
    Jet xc[3];
    for (int a = 0; a < 3; ++a) {
      xc[a] = Jet(v.cam_from_world.translation[a]);
      for (int b = 0; b < 3; ++b) xc[a] += r(a, b) * x[b];
    }
    if (!(xc[2].a > 0.0)) *in_front = false;
    const auto params = v.intrinsics->IntrinsicParams();
    Jet intr[kNumIntrinsicParams], dist[kNumDistortionParams], pixel[2];
    for (int k = 0; k < kNumIntrinsicParams; ++k) intr[k] = Jet(params[k]);
    for (int k = 0; k < kNumDistortionParams; ++k) dist[k] = Jet(v.intrinsics->dist[k]);
    ProjectToPixel(intr, dist, xc, pixel);
    for (int a = 0; a < 2; ++a) {
      (*residuals)(2 * i + a) = pixel[a].a - v.pixel[a];
      jacobian->row(2 * i + a) = pixel[a].v.transpose();
    }
  }
  return residuals->squaredNorm();
}

}  // namespace

Status TriangulationOptions::Check() const {
  if (!(min_triangulation_angle_deg >= 0.0) || !(min_triangulation_angle_deg < 90.0)) {
    return InvalidArgument("TriangulationOptions.min_triangulation_angle_deg must be in [0, 90)");
  }
  if (max_refinement_iterations < 0) {
    return InvalidArgument("TriangulationOptions.max_refinement_iterations must be >= 0");
  }
  return Status::Ok();
}

StatusOr<TriangulatedPoint> TriangulatePoint(const std::vector<TriangulationView>& views,
                                             const TriangulationOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  const int n = static_cast<int>(views.size());
  if (n < 2) {
    return FailedPrecondition("triangulation needs at least 2 views, got " + std::to_string(n));
  }
  // Rays in the world and the DLT system: for each view, the two rows of [x]_x P.
  std::vector<Eigen::Vector3d> rays(n);
  Eigen::MatrixXd a(2 * n, 4);
  for (int i = 0; i < n; ++i) {
    const TriangulationView& v = views[i];
    if (v.intrinsics == nullptr) return InvalidArgument("triangulation: a view has no camera");
    Eigen::Vector2d normalized;
    if (!v.pixel.allFinite() || !v.intrinsics->Unproject(v.pixel, &normalized)) {
      return FailedPrecondition("triangulation: view " + std::to_string(i) +
                                " has a pixel that cannot be undistorted");
    }
    const Eigen::Matrix<double, 3, 4> p = v.cam_from_world.Matrix();
    a.row(2 * i) = normalized.x() * p.row(2) - p.row(0);
    a.row(2 * i + 1) = normalized.y() * p.row(2) - p.row(1);
    // Each row pair is scaled to unit norm so that near cameras do not dominate.
    const double s = std::max(a.row(2 * i).norm(), a.row(2 * i + 1).norm());
    if (s > 0.0) a.middleRows(2 * i, 2) /= s;
    rays[i] = v.cam_from_world.rotation.conjugate() *
              Eigen::Vector3d(normalized.x(), normalized.y(), 1.0).normalized();
  }
  double max_angle = 0.0;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      // The angle between the rays' lines: two cameras facing each other through the point see
      // it along one line (180 degrees between the rays), which fixes no depth on it.
      const double c = std::min(std::abs(rays[i].dot(rays[j])), 1.0);
      max_angle = std::max(max_angle, std::acos(c) * 180.0 / kPi);
    }
  }
  if (max_angle < options.min_triangulation_angle_deg) {
    return FailedPrecondition("triangulation: the rays are nearly parallel (largest angle " +
                              std::to_string(max_angle) + " deg)");
  }
  // The null vector of the (row-normalized) DLT system: the eigenvector of its 4x4 normal
  // matrix with the smallest eigenvalue (eigenvalues ascending).
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix4d> eig(a.transpose() * a);
  const Eigen::Vector4d h = eig.eigenvectors().col(0);
  if (!(std::abs(h[3]) > 1e-15)) {
    return FailedPrecondition("triangulation: the point is at infinity");
  }
  Eigen::Vector3d point = h.head<3>() / h[3];

  // Gauss-Newton with step halving on the pixel reprojection error.
  Eigen::VectorXd r;
  Eigen::MatrixXd j;
  bool in_front = true;
  double cost = Residuals(views, point, &r, &j, &in_front);
  for (int iter = 0; iter < options.max_refinement_iterations; ++iter) {
    const Eigen::Matrix3d jtj = j.transpose() * j;
    const Eigen::Vector3d step = jtj.ldlt().solve(-j.transpose() * r);
    if (!step.allFinite()) break;
    double scale = 1.0;
    bool improved = false;
    for (int half = 0; half < 8; ++half, scale *= 0.5) {
      Eigen::VectorXd r2;
      Eigen::MatrixXd j2;
      bool front2 = true;
      const Eigen::Vector3d candidate = point + scale * step;
      const double cost2 = Residuals(views, candidate, &r2, &j2, &front2);
      if (std::isfinite(cost2) && cost2 <= cost) {
        point = candidate;
        r = r2;
        j = j2;
        in_front = front2;
        improved = cost - cost2 > 1e-10 * (1.0 + cost);
        cost = cost2;
        break;
      }
    }
    if (!improved || step.norm() < 1e-12 * (1.0 + point.norm())) break;
  }
  if (!in_front) {
    return FailedPrecondition("triangulation: the point is behind at least one camera");
  }
  TriangulatedPoint out;
  out.point_in_world = point;
  out.rms_px = std::sqrt(cost / n);
  out.max_angle_deg = max_angle;
  out.num_views = n;
  return out;
}

}  // namespace plumb
