// SPDX-License-Identifier: Apache-2.0
// The reprojection error of one bead of the string, as a templated functor for Ceres autodiff,
// used by the single-camera refinement (Zhang (2004), eq. (2.46)) and, as the autodiff reference,
// by the test and benchmark of the network's hand-written cost
// (solver/network/network_bead_cost.h).
//
// Bead k of the string at one instant lies at
//   bead_in_world = fixed_point_in_world + distance_m * direction_in_world   (|direction| = 1)
// and is seen at
//   pixel = ProjectToPixel(intrinsics, distortion, cam_from_world * bead_in_world)
// The residual is (pixel - observed_px) / sigma_px, two values.
//
// Parameter blocks, in this order (those in brackets only in the variants that have them):
//   intrinsics[5]                  fx fy cx cy skew (solver/camera_model.h)
//   [distortion[5]]                k1 k2 p1 p2 k3
//   [cam_from_world_rotation[4]]   unit quaternion in Eigen's memory order x y z w: give it
//                                  ceres::EigenQuaternionManifold
//   [cam_from_world_translation[3]] metres
//   fixed_point_in_world[3]        metres
//   direction_in_world[3]          unit vector: give it ceres::SphereManifold<3>
// Without the pose blocks the world frame is the camera frame (identity cam_from_world).
// The functor returns false (a rejected step for Ceres) when the bead is not in front of the
// camera, so that the optimizer never crosses to the mirrored solution behind it.
#pragma once

#include <ceres/autodiff_cost_function.h>
#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "solver/camera_model.h"

namespace plumb {

class BeadReprojectionError {
 public:
  BeadReprojectionError(const Eigen::Vector2d& observed_px, double distance_m,
                        double sigma_px = 1.0)
      : observed_px_(observed_px), distance_m_(distance_m), inv_sigma_(1.0 / sigma_px) {}

  // The residual for any combination of blocks; `distortion`, `rotation` and `translation` may
  // be nullptr (no distortion; identity pose).
  template <typename T>
  bool Evaluate(const T* intrinsics, const T* distortion, const T* rotation, const T* translation,
                const T* fixed_point_in_world, const T* direction_in_world, T* residuals) const {
    using Vec3 = Eigen::Matrix<T, 3, 1>;
    const Eigen::Map<const Vec3> fixed_point(fixed_point_in_world);
    const Eigen::Map<const Vec3> direction(direction_in_world);
    Vec3 point = fixed_point + T(distance_m_) * direction;
    if (rotation != nullptr) {
      const Eigen::Map<const Eigen::Quaternion<T>> q(rotation);
      point = q * point;
    }
    if (translation != nullptr) point += Eigen::Map<const Vec3>(translation);
    if (!(point[2] > T(0))) return false;
    T pixel[2];
    ProjectToPixel(intrinsics, distortion, point.data(), pixel);
    residuals[0] = (pixel[0] - T(observed_px_[0])) * T(inv_sigma_);
    residuals[1] = (pixel[1] - T(observed_px_[1])) * T(inv_sigma_);
    return true;
  }

  const Eigen::Vector2d& observed_px() const { return observed_px_; }
  double distance_m() const { return distance_m_; }

 private:
  Eigen::Vector2d observed_px_;
  double distance_m_;
  double inv_sigma_;
};

// Blocks: intrinsics, fixed_point_in_world, direction_in_world (camera frame = world frame).
struct BeadReprojectionFunctor : BeadReprojectionError {
  using BeadReprojectionError::BeadReprojectionError;
  template <typename T>
  bool operator()(const T* intrinsics, const T* fixed_point, const T* direction,
                  T* residuals) const {
    return Evaluate<T>(intrinsics, nullptr, nullptr, nullptr, fixed_point, direction, residuals);
  }
};

// Blocks: intrinsics, distortion, fixed_point_in_world, direction_in_world.
struct BeadReprojectionDistortedFunctor : BeadReprojectionError {
  using BeadReprojectionError::BeadReprojectionError;
  template <typename T>
  bool operator()(const T* intrinsics, const T* distortion, const T* fixed_point,
                  const T* direction, T* residuals) const {
    return Evaluate<T>(intrinsics, distortion, nullptr, nullptr, fixed_point, direction, residuals);
  }
};

// Blocks: intrinsics, rotation, translation, fixed_point_in_world, direction_in_world.
struct BeadReprojectionPosedFunctor : BeadReprojectionError {
  using BeadReprojectionError::BeadReprojectionError;
  template <typename T>
  bool operator()(const T* intrinsics, const T* rotation, const T* translation,
                  const T* fixed_point, const T* direction, T* residuals) const {
    return Evaluate<T>(intrinsics, nullptr, rotation, translation, fixed_point, direction,
                       residuals);
  }
};

// Blocks: intrinsics, distortion, rotation, translation, fixed_point_in_world,
// direction_in_world.
struct BeadReprojectionPosedDistortedFunctor : BeadReprojectionError {
  using BeadReprojectionError::BeadReprojectionError;
  template <typename T>
  bool operator()(const T* intrinsics, const T* distortion, const T* rotation, const T* translation,
                  const T* fixed_point, const T* direction, T* residuals) const {
    return Evaluate<T>(intrinsics, distortion, rotation, translation, fixed_point, direction,
                       residuals);
  }
};

// The autodiff cost function of the variant with the blocks listed above; the caller owns it
// (or hands it to a ceres::Problem, which takes ownership by default).
inline ceres::CostFunction* CreateBeadReprojectionCost(const Eigen::Vector2d& observed_px,
                                                       double distance_m, bool with_distortion,
                                                       bool with_pose, double sigma_px = 1.0) {
  constexpr int kI = kNumIntrinsicParams;
  constexpr int kD = kNumDistortionParams;
  if (with_pose) {
    if (with_distortion) {
      return new ceres::AutoDiffCostFunction<BeadReprojectionPosedDistortedFunctor, 2, kI, kD, 4, 3,
                                             3, 3>(
          new BeadReprojectionPosedDistortedFunctor(observed_px, distance_m, sigma_px));
    }
    return new ceres::AutoDiffCostFunction<BeadReprojectionPosedFunctor, 2, kI, 4, 3, 3, 3>(
        new BeadReprojectionPosedFunctor(observed_px, distance_m, sigma_px));
  }
  if (with_distortion) {
    return new ceres::AutoDiffCostFunction<BeadReprojectionDistortedFunctor, 2, kI, kD, 3, 3>(
        new BeadReprojectionDistortedFunctor(observed_px, distance_m, sigma_px));
  }
  return new ceres::AutoDiffCostFunction<BeadReprojectionFunctor, 2, kI, 3, 3>(
      new BeadReprojectionFunctor(observed_px, distance_m, sigma_px));
}

}  // namespace plumb
