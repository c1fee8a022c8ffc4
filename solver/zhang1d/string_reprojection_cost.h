// SPDX-License-Identifier: Apache-2.0
// The reprojection errors of all beads of the string that one camera saw at one instant, with a
// hand-written Jacobian, for the single-camera refinement without distortion (the hot loop of
// solver/zhang1d: one residual block per instant instead of one per bead, and no jets).
// string_reprojection_cost_test checks it against the autodiff BeadReprojectionFunctor with
// ceres::GradientChecker; zhang1d_benchmark measures both.
//
// Residuals 2k, 2k+1: (ProjectToPixel(intrinsics, fixed_point + d_k * direction) - observed_k)
// / sigma_px, camera frame = world frame, no distortion. Parameter blocks: intrinsics [fx fy cx
// cy skew] (5), fixed_point_in_cam (3), direction_in_cam (3, unit: ceres::SphereManifold<3>).
// Evaluate returns false when a bead is not in front of the camera.
#pragma once

#include <ceres/cost_function.h>

#include <Eigen/Core>
#include <vector>

#include "solver/camera_model.h"

namespace plumb {

class StringReprojectionCost final : public ceres::CostFunction {
 public:
  // One observed pixel and distance from the fixed point (metres) per bead.
  StringReprojectionCost(std::vector<Eigen::Vector2d> observed_px, std::vector<double> distances_m,
                         double sigma_px = 1.0)
      : observed_px_(std::move(observed_px)),
        distances_m_(std::move(distances_m)),
        inv_sigma_(1.0 / sigma_px) {
    set_num_residuals(2 * static_cast<int>(observed_px_.size()));
    *mutable_parameter_block_sizes() = {kNumIntrinsicParams, 3, 3};
  }

  bool Evaluate(double const* const* parameters, double* residuals,
                double** jacobians) const override {
    const double* k = parameters[0];
    const Eigen::Map<const Eigen::Vector3d> a(parameters[1]);
    const Eigen::Map<const Eigen::Vector3d> n(parameters[2]);
    const double fx = k[kFx], fy = k[kFy], cx = k[kCx], cy = k[kCy], skew = k[kSkew];
    const int beads = static_cast<int>(observed_px_.size());
    for (int b = 0; b < beads; ++b) {
      const double d = distances_m_[b];
      const Eigen::Vector3d p = a + d * n;
      if (!(p.z() > 0.0)) return false;
      const double inv_z = 1.0 / p.z();
      const double x = p.x() * inv_z;
      const double y = p.y() * inv_z;
      residuals[2 * b] = (fx * x + skew * y + cx - observed_px_[b].x()) * inv_sigma_;
      residuals[2 * b + 1] = (fy * y + cy - observed_px_[b].y()) * inv_sigma_;
      if (jacobians == nullptr) continue;
      // Rows of blocks are row-major: row r of block j starts at jacobians[j][r * size_j].
      if (jacobians[0] != nullptr) {
        double* ju = jacobians[0] + (2 * b) * kNumIntrinsicParams;
        double* jv = ju + kNumIntrinsicParams;
        ju[kFx] = x * inv_sigma_;
        ju[kFy] = 0.0;
        ju[kCx] = inv_sigma_;
        ju[kCy] = 0.0;
        ju[kSkew] = y * inv_sigma_;
        jv[kFx] = 0.0;
        jv[kFy] = y * inv_sigma_;
        jv[kCx] = 0.0;
        jv[kCy] = inv_sigma_;
        jv[kSkew] = 0.0;
      }
      if (jacobians[1] == nullptr && jacobians[2] == nullptr) continue;
      // d pixel / d point: [fx/z, skew/z, -(fx x + skew y)/z; 0, fy/z, -fy y/z].
      const double s = inv_sigma_ * inv_z;
      const double du[3] = {fx * s, skew * s, -(fx * x + skew * y) * s};
      const double dv[3] = {0.0, fy * s, -fy * y * s};
      if (jacobians[1] != nullptr) {
        double* ju = jacobians[1] + (2 * b) * 3;
        for (int c = 0; c < 3; ++c) {
          ju[c] = du[c];
          ju[3 + c] = dv[c];
        }
      }
      if (jacobians[2] != nullptr) {
        double* ju = jacobians[2] + (2 * b) * 3;
        for (int c = 0; c < 3; ++c) {
          ju[c] = d * du[c];
          ju[3 + c] = d * dv[c];
        }
      }
    }
    return true;
  }

 private:
  std::vector<Eigen::Vector2d> observed_px_;
  std::vector<double> distances_m_;
  double inv_sigma_;
};

}  // namespace plumb
