// SPDX-License-Identifier: Apache-2.0
// The reprojection residual of one bead in the network bundle adjustment, with a hand-written
// Jacobian (the bundle evaluates it for every detected bead of every camera at every iteration,
// so it is the hot loop; network_bundle_benchmark compares it with autodiff and
// network_bead_cost_test checks it against autodiff with ceres::GradientChecker).
//
// The bead lies at bead_in_world = fixed_point_in_world + d * direction (direction a unit vector
// along the string), the camera sees it at x_cam = R(q) bead_in_world + t (cam_from_world), and
// projects it with ProjectToPixel of solver/camera_model.h. Residual = projection - observed
// pixel, in pixels.
//
// Parameter blocks, in order: intrinsics [fx fy cx cy skew] (5), distortion [k1 k2 p1 p2 k3] (5),
// cam_from_world rotation as an Eigen quaternion [x y z w] (4, use ceres::EigenQuaternionManifold),
// cam_from_world translation (3), fixed_point_in_world (3), direction (3, use
// ceres::SphereManifold<3>).
#pragma once

#include <ceres/sized_cost_function.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "solver/camera_model.h"

namespace plumb {

// Projection of a camera-frame point with the derivatives the bundle needs: d pixel / d
// intrinsics (2x5), d pixel / d distortion (2x5) and d pixel / d point_in_cam (2x3). Any
// Jacobian pointer may be null. Returns false when the point is not in front of the camera.
inline bool ProjectWithJacobians(const double* intrinsics, const double* dist,
                                 const double* point_in_cam, double* pixel,
                                 Eigen::Matrix<double, 2, 5, Eigen::RowMajor>* d_intrinsics,
                                 Eigen::Matrix<double, 2, 5, Eigen::RowMajor>* d_dist,
                                 Eigen::Matrix<double, 2, 3, Eigen::RowMajor>* d_point) {
  const double z = point_in_cam[2];
  if (!(z > 0.0)) return false;
  const double inv_z = 1.0 / z;
  const double x = point_in_cam[0] * inv_z;
  const double y = point_in_cam[1] * inv_z;
  const double k1 = dist[kK1], k2 = dist[kK2], p1 = dist[kP1], p2 = dist[kP2], k3 = dist[kK3];
  const double r2 = x * x + y * y;
  const double r4 = r2 * r2;
  const double r6 = r4 * r2;
  const double radial = 1.0 + k1 * r2 + k2 * r4 + k3 * r6;
  const double xy = x * y;
  const double xd = x * radial + 2.0 * p1 * xy + p2 * (r2 + 2.0 * x * x);
  const double yd = y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * xy;
  const double fx = intrinsics[kFx], fy = intrinsics[kFy], skew = intrinsics[kSkew];
  pixel[0] = fx * xd + skew * yd + intrinsics[kCx];
  pixel[1] = fy * yd + intrinsics[kCy];
  if (d_intrinsics != nullptr) {
    *d_intrinsics << xd, 0.0, 1.0, 0.0, yd,  //
        0.0, yd, 0.0, 1.0, 0.0;
  }
  if (d_dist == nullptr && d_point == nullptr) return true;
  // d (xd, yd) / d distortion, then through K's upper 2x2 [fx skew; 0 fy].
  if (d_dist != nullptr) {
    const double dxd[5] = {x * r2, x * r4, 2.0 * xy, r2 + 2.0 * x * x, x * r6};
    const double dyd[5] = {y * r2, y * r4, r2 + 2.0 * y * y, 2.0 * xy, y * r6};
    for (int k = 0; k < 5; ++k) {
      (*d_dist)(0, k) = fx * dxd[k] + skew * dyd[k];
      (*d_dist)(1, k) = fy * dyd[k];
    }
  }
  if (d_point != nullptr) {
    const double dradial_dr2 = k1 + 2.0 * k2 * r2 + 3.0 * k3 * r4;
    // d (xd, yd) / d (x, y).
    const double a00 = radial + 2.0 * x * x * dradial_dr2 + 2.0 * p1 * y + 6.0 * p2 * x;
    const double a01 = 2.0 * xy * dradial_dr2 + 2.0 * p1 * x + 2.0 * p2 * y;
    const double a11 = radial + 2.0 * y * y * dradial_dr2 + 6.0 * p1 * y + 2.0 * p2 * x;
    // d pixel / d (x, y) = [fx skew; 0 fy] * [a00 a01; a01 a11].
    const double b00 = fx * a00 + skew * a01, b01 = fx * a01 + skew * a11;
    const double b10 = fy * a01, b11 = fy * a11;
    // d (x, y) / d point = [1/z 0 -x/z; 0 1/z -y/z].
    *d_point << b00 * inv_z, b01 * inv_z, -(b00 * x + b01 * y) * inv_z,  //
        b10 * inv_z, b11 * inv_z, -(b10 * x + b11 * y) * inv_z;
  }
  return true;
}

class NetworkBeadCost final : public ceres::SizedCostFunction<2, 5, 5, 4, 3, 3, 3> {
 public:
  NetworkBeadCost(double bead_distance_m, const Eigen::Vector2d& observed_px)
      : distance_(bead_distance_m), observed_(observed_px) {}

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* intrinsics = parameters[0];
    const double* dist = parameters[1];
    const double* q = parameters[2];  // x y z w
    const double* t = parameters[3];
    const double* fixed_point = parameters[4];
    const double* direction = parameters[5];
    const Eigen::Vector3d bead(fixed_point[0] + distance_ * direction[0],
                               fixed_point[1] + distance_ * direction[1],
                               fixed_point[2] + distance_ * direction[2]);
    const Eigen::Map<const Eigen::Quaterniond> rotation(q);
    // R(q) for a unit quaternion; the Jacobian below is that of the same unit-norm formula.
    const Eigen::Matrix3d r = rotation.toRotationMatrix();
    const Eigen::Vector3d point_in_cam = r * bead + Eigen::Vector3d(t[0], t[1], t[2]);

    Eigen::Matrix<double, 2, 5, Eigen::RowMajor> d_intr, d_dist;
    Eigen::Matrix<double, 2, 3, Eigen::RowMajor> d_point;
    const bool need = jacobians != nullptr;
    double pixel[2];
    if (!ProjectWithJacobians(intrinsics, dist, point_in_cam.data(), pixel,
                              need ? &d_intr : nullptr, need ? &d_dist : nullptr,
                              need ? &d_point : nullptr)) {
      return false;  // Behind the camera: Ceres rejects the step.
    }
    residuals[0] = pixel[0] - observed_[0];
    residuals[1] = pixel[1] - observed_[1];
    if (!need) return true;

    using Mat2x3 = Eigen::Matrix<double, 2, 3, Eigen::RowMajor>;
    if (jacobians[0] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 2, 5, Eigen::RowMajor>> j(jacobians[0]);
      j = d_intr;
    }
    if (jacobians[1] != nullptr) {
      Eigen::Map<Eigen::Matrix<double, 2, 5, Eigen::RowMajor>> j(jacobians[1]);
      j = d_dist;
    }
    if (jacobians[2] != nullptr) {
      // R(q) X = X + 2 w (v x X) + 2 v x (v x X) for q = (v, w):
      //   d/dv = -2 w [X]x + 2 ((v.X) I + v X^T - 2 X v^T),   d/dw = 2 v x X.
      const Eigen::Vector3d v(q[0], q[1], q[2]);
      const double w = q[3];
      Eigen::Matrix3d cross;
      cross << 0.0, -bead.z(), bead.y(), bead.z(), 0.0, -bead.x(), -bead.y(), bead.x(), 0.0;
      Eigen::Matrix<double, 3, 4> d_rot;
      d_rot.leftCols<3>() =
          -2.0 * w * cross + 2.0 * (v.dot(bead) * Eigen::Matrix3d::Identity() +
                                    v * bead.transpose() - 2.0 * bead * v.transpose());
      d_rot.col(3) = 2.0 * v.cross(bead);
      Eigen::Map<Eigen::Matrix<double, 2, 4, Eigen::RowMajor>> j(jacobians[2]);
      j = d_point * d_rot;
    }
    if (jacobians[3] != nullptr) {
      Eigen::Map<Mat2x3> j(jacobians[3]);
      j = d_point;
    }
    if (jacobians[4] != nullptr || jacobians[5] != nullptr) {
      const Mat2x3 d_bead = d_point * r;
      if (jacobians[4] != nullptr) {
        Eigen::Map<Mat2x3> j(jacobians[4]);
        j = d_bead;
      }
      if (jacobians[5] != nullptr) {
        Eigen::Map<Mat2x3> j(jacobians[5]);
        j = distance_ * d_bead;
      }
    }
    return true;
  }

 private:
  double distance_;
  Eigen::Vector2d observed_;
};

}  // namespace plumb
