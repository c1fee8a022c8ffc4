// SPDX-License-Identifier: Apache-2.0
// Tests of the known-target problem: the autodiff Jacobians of the reprojection functor against
// finite differences, the linear distortion (2.28) on exact data,
// and the nested distortion ladder (the covariance is checked by Monte Carlo in
// planar_calibration_test and stereo_calibration_test).
#include "solver/plane/target_bundle.h"

#include <ceres/manifold.h>
#include <gtest/gtest.h>

#include <array>
#include <memory>

#include "solver/plane/plane_test_util.h"
#include "solver/plane/target_reprojection_cost.h"

namespace plumb {
namespace {

TEST(TargetReprojectionError, JacobiansMatchFiniteDifferencesOnTheManifolds) {
  const Eigen::Vector3d point(0.12, -0.03, 0.05);
  std::unique_ptr<ceres::CostFunction> cost(
      TargetReprojectionError::Create(point, Eigen::Vector2d(300.0, 250.0)));
  double intr[5] = {810, 790, 331, 236, 1.2};
  double dist[5] = {-0.2, 0.05, 1e-3, -2e-3, 0.01};
  Eigen::Quaterniond qc(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()));
  Eigen::Quaterniond qp(Eigen::AngleAxisd(-0.5, Eigen::Vector3d(-1, 0.5, 0.2).normalized()));
  double tc[3] = {0.1, -0.05, 0.02}, tp[3] = {-0.05, 0.02, 0.6};
  const double* blocks[] = {intr, dist, qc.coeffs().data(), tc, qp.coeffs().data(), tp};
  ceres::EigenQuaternionManifold quaternion;
  // Central differences of every block in its tangent space (Plus of the quaternion manifold:
  // Ceres' GradientChecker differentiates the camera quaternion in the ambient space and
  // disagrees there by ~1 % with both this and the autodiff, so it is not used here).
  const int sizes[6] = {5, 5, 4, 3, 4, 3};
  for (int b = 0; b < 6; ++b) {
    double* x = const_cast<double*>(blocks[b]);
    const std::vector<double> x0(x, x + sizes[b]);
    const bool is_quaternion = b == 2 || b == 4;
    const int tangent = is_quaternion ? 3 : sizes[b];
    Eigen::Matrix<double, 4, 3, Eigen::RowMajor> plus_jac;
    quaternion.PlusJacobian(x0.data(), plus_jac.data());
    std::vector<double> ambient(2 * sizes[b]);
    double r0[2];
    double* jac[6] = {nullptr, nullptr, nullptr, nullptr, nullptr, nullptr};
    jac[b] = ambient.data();
    ASSERT_TRUE(cost->Evaluate(blocks, r0, jac));
    const Eigen::Map<const Eigen::Matrix<double, 2, Eigen::Dynamic, Eigen::RowMajor>> j(
        ambient.data(), 2, sizes[b]);
    const Eigen::MatrixXd user = is_quaternion ? Eigen::MatrixXd(j * plus_jac) : Eigen::MatrixXd(j);
    for (int k = 0; k < tangent; ++k) {
      const double h = 1e-6 * std::max(1.0, std::abs(is_quaternion ? 1.0 : x0[k]));
      double rp[2], rm[2];
      for (double sign : {1.0, -1.0}) {
        if (is_quaternion) {
          double d[3] = {0, 0, 0};
          d[k] = sign * h;
          quaternion.Plus(x0.data(), d, x);
        } else {
          x[k] = x0[k] + sign * h;
        }
        cost->Evaluate(blocks, sign > 0 ? rp : rm, nullptr);
        std::copy(x0.begin(), x0.end(), x);
      }
      for (int row = 0; row < 2; ++row) {
        const double numeric = (rp[row] - rm[row]) / (2 * h);
        EXPECT_NEAR(user(row, k), numeric, 1e-6 * std::max(1.0, std::abs(numeric)))
            << "block " << b << " row " << row << " col " << k;
      }
    }
  }
  // The value is the camera model's projection.
  CameraIntrinsics k;
  k.SetIntrinsicParams(intr);
  for (int i = 0; i < 5; ++i) k.dist[i] = dist[i];
  const Eigen::Vector3d x =
      qc * (qp * point + Eigen::Map<Eigen::Vector3d>(tp)) + Eigen::Map<Eigen::Vector3d>(tc);
  Eigen::Vector2d px;
  ASSERT_TRUE(k.Project(x, &px));
  double r[2];
  ASSERT_TRUE(cost->Evaluate(blocks, r, nullptr));
  EXPECT_NEAR(r[0], px.x() - 300.0, 1e-9);
  EXPECT_NEAR(r[1], px.y() - 250.0, 1e-9);
}

TargetBundleProblem PlanarProblem(const CameraIntrinsics& k, double sigma) {
  const PlanarInput in = plane_test::TestInput(k, 8, sigma, 31);
  const auto poses = plane_test::TestPoses(8, 31, in.board_points);
  TargetBundleProblem p;
  for (const auto& b : in.board_points) p.target_points.emplace_back(b.x(), b.y(), 0.0);
  TargetCamera cam;
  cam.intrinsics = k;
  cam.pose_fixed = true;
  cam.estimate = {true, true, true, true, true};
  p.cameras.push_back(cam);
  for (size_t i = 0; i < poses.size(); ++i) {
    p.ref_from_target.push_back(poses[i]);
    p.placement_fixed.push_back(false);
    for (size_t j = 0; j < in.views[i].uv.size(); ++j) {
      p.observations.push_back(
          {0, static_cast<int>(i), in.views[i].point_ids[j], in.views[i].uv[j]});
    }
  }
  return p;
}

TEST(TargetBundle, LinearDistortionIsExactOnExactData) {
  CameraIntrinsics k = plane_test::TestCamera(true);
  k.skew = 0.7;
  k.dist = {-0.2, 0.06, 4e-4, -3e-4, 0.01};
  TargetBundleProblem p = PlanarProblem(k, 0.0);
  p.cameras[0].intrinsics.dist = {};
  ASSERT_TRUE(EstimateDistortionLinear(&p, 0).ok());
  for (int d = 0; d < kNumDistortionParams; ++d) {
    EXPECT_NEAR(p.cameras[0].intrinsics.dist[d], k.dist[d], 1e-9) << d;
  }
}

TEST(TargetBundle, DistortionLadderIsNestedWithinTheLargestModel) {
  const auto ladder = DistortionLadder({true, true, true, true, false});
  ASSERT_EQ(ladder.size(), 4u);
  EXPECT_EQ(ladder[0], (DistortionSet{false, false, false, false, false}));
  EXPECT_EQ(ladder[3], (DistortionSet{true, true, true, true, false}));
  const auto k1p1 = DistortionLadder({true, false, true, false, false});
  ASSERT_EQ(k1p1.size(), 3u);  // none, k1, k1,p1
  EXPECT_EQ(k1p1[2], (DistortionSet{true, false, true, false, false}));
}

}  // namespace
}  // namespace plumb
