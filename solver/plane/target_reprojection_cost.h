// SPDX-License-Identifier: Apache-2.0
// The reprojection error of one point of a calibration target (chessboard corner, surveyed 3D
// point) as a templated functor for Ceres autodiff: the residual of (2.17), (2.29) and (2.30).
//
// A target point X (target frame, metres) seen by camera c in placement i is at
//   x_cam = cam_from_ref * (ref_from_target * X)
// and is seen at ProjectToPixel(intrinsics, distortion, x_cam) (solver/camera_model.h). `ref` is
// the frame of the problem's gauge: the (first) camera for plane and stereo calibration, the
// target's first placement for a surveyed 3D target. The residual is pixel - observed, two
// values, pixels.
//
// Parameter blocks, in this order:
//   intrinsics[5]           fx fy cx cy skew
//   distortion[5]           k1 k2 p1 p2 k3
//   cam_from_ref_q[4]       unit quaternion, Eigen order x y z w (ceres::EigenQuaternionManifold)
//   cam_from_ref_t[3]       metres
//   ref_from_target_q[4]    unit quaternion, Eigen order
//   ref_from_target_t[3]    metres
// A pose held fixed (the gauge) is a constant block. The functor returns false (a rejected
// step) when the point is not in front of the camera.
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "solver/camera_model.h"

namespace plumb {

class TargetReprojectionError {
 public:
  TargetReprojectionError(const Eigen::Vector3d& point_in_target, const Eigen::Vector2d& observed)
      : point_(point_in_target), observed_(observed) {}

  template <typename T>
  bool operator()(const T* intrinsics, const T* distortion, const T* cam_q, const T* cam_t,
                  const T* ref_q, const T* ref_t, T* residuals) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Eigen::Quaternion<T>> q_ref(ref_q);
    const Eigen::Map<const Eigen::Quaternion<T>> q_cam(cam_q);
    const Vec3 in_ref = q_ref * point_.cast<T>() + Eigen::Map<const Vec3>(ref_t);
    const Vec3 in_cam = q_cam * in_ref + Eigen::Map<const Vec3>(cam_t);
    if (!(in_cam[2] > T(0))) return false;
    T pixel[2];
    ProjectToPixel(intrinsics, distortion, in_cam.data(), pixel);
    residuals[0] = pixel[0] - T(observed_.x());
    residuals[1] = pixel[1] - T(observed_.y());
    return true;
  }

  // The caller (or the ceres::Problem it is given to) owns the result.
  static ceres::CostFunction* Create(const Eigen::Vector3d& point_in_target,
                                     const Eigen::Vector2d& observed) {
    return new ceres::AutoDiffCostFunction<TargetReprojectionError, 2, kNumIntrinsicParams,
                                           kNumDistortionParams, 4, 3, 4, 3>(
        new TargetReprojectionError(point_in_target, observed));
  }

 private:
  Eigen::Vector3d point_;
  Eigen::Vector2d observed_;
};

}  // namespace plumb
