// SPDX-License-Identifier: Apache-2.0
// Tests of the bead reprojection cost: its value against the plain camera model, its autodiff
// Jacobians against finite differences (ceres::GradientChecker, on the manifolds the solvers
// use), and its refusal of beads behind the camera.
#include "solver/zhang1d/bead_reprojection.h"

#include <ceres/gradient_checker.h>
#include <ceres/manifold.h>
#include <ceres/sphere_manifold.h>
#include <gtest/gtest.h>

#include <memory>
#include <random>
#include <vector>

namespace plumb {
namespace {

struct Scene {
  double intrinsics[5] = {812.0, 790.0, 330.5, 244.25, 1.5};
  double distortion[5] = {-0.12, 0.03, 0.001, -0.002, 0.004};
  Eigen::Quaterniond rotation;
  double translation[3] = {0.1, -0.05, 0.3};
  double fixed_point[3] = {0.05, -0.4, 1.7};
  double direction[3] = {0.0, 0.0, 0.0};
  double distance_m = 0.55;
};

Scene RandomScene(std::mt19937* rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Scene s;
  s.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.2 * normal(*rng), Eigen::Vector3d::UnitX()) *
                                  Eigen::AngleAxisd(0.2 * normal(*rng), Eigen::Vector3d::UnitY()));
  Eigen::Vector3d d(0.3 * normal(*rng), 1.0, 0.3 * normal(*rng));
  d.normalize();
  for (int i = 0; i < 3; ++i) s.direction[i] = d[i];
  return s;
}

Eigen::Vector2d ExpectedPixel(const Scene& s, bool with_distortion, bool with_pose) {
  Eigen::Vector3d p = Eigen::Map<const Eigen::Vector3d>(s.fixed_point) +
                      s.distance_m * Eigen::Map<const Eigen::Vector3d>(s.direction);
  if (with_pose) p = s.rotation * p + Eigen::Map<const Eigen::Vector3d>(s.translation);
  CameraIntrinsics cam;
  cam.SetIntrinsicParams(s.intrinsics);
  if (with_distortion) {
    for (int i = 0; i < 5; ++i) cam.dist[i] = s.distortion[i];
  }
  Eigen::Vector2d pixel;
  EXPECT_TRUE(cam.Project(p, &pixel));
  return pixel;
}

class BeadReprojectionVariants : public ::testing::TestWithParam<std::tuple<bool, bool>> {};

TEST_P(BeadReprojectionVariants, ValueMatchesCameraModelAndJacobianMatchesFiniteDifferences) {
  const auto [with_distortion, with_pose] = GetParam();
  std::mt19937 rng(7);
  ceres::SphereManifold<3> sphere;
  ceres::EigenQuaternionManifold quaternion;
  for (int trial = 0; trial < 20; ++trial) {
    Scene s = RandomScene(&rng);
    const Eigen::Vector2d truth = ExpectedPixel(s, with_distortion, with_pose);
    const Eigen::Vector2d observed = truth + Eigen::Vector2d(0.7, -1.3);
    const double sigma = 0.5;
    std::unique_ptr<ceres::CostFunction> cost(
        CreateBeadReprojectionCost(observed, s.distance_m, with_distortion, with_pose, sigma));

    std::vector<const double*> blocks = {s.intrinsics};
    std::vector<const ceres::Manifold*> manifolds = {nullptr};
    if (with_distortion) {
      blocks.push_back(s.distortion);
      manifolds.push_back(nullptr);
    }
    if (with_pose) {
      blocks.push_back(s.rotation.coeffs().data());
      manifolds.push_back(&quaternion);
      blocks.push_back(s.translation);
      manifolds.push_back(nullptr);
    }
    blocks.push_back(s.fixed_point);
    manifolds.push_back(nullptr);
    blocks.push_back(s.direction);
    manifolds.push_back(&sphere);
    ASSERT_EQ(cost->parameter_block_sizes().size(), blocks.size());

    double residuals[2];
    ASSERT_TRUE(cost->Evaluate(blocks.data(), residuals, nullptr));
    EXPECT_NEAR(residuals[0], (truth.x() - observed.x()) / sigma, 1e-9);
    EXPECT_NEAR(residuals[1], (truth.y() - observed.y()) / sigma, 1e-9);

    // GradientChecker differentiates by Ridders' method; its default first step (1% of each
    // parameter) is too coarse for the distortion polynomial, 0.1% converges to ~1e-6.
    ceres::NumericDiffOptions numeric;
    numeric.ridders_relative_initial_step_size = 1e-3;
    ceres::GradientChecker checker(cost.get(), &manifolds, numeric);
    ceres::GradientChecker::ProbeResults results;
    EXPECT_TRUE(checker.Probe(blocks.data(), 1e-5, &results)) << results.error_log;
  }
}

INSTANTIATE_TEST_SUITE_P(AllVariants, BeadReprojectionVariants,
                         ::testing::Combine(::testing::Bool(), ::testing::Bool()));

TEST(BeadReprojection, RejectsBeadBehindCamera) {
  Scene s;
  s.direction[2] = -1.0;  // 0.55 m towards the camera from 1.7 m: still in front.
  s.distance_m = 2.0;     // 2 m: behind.
  std::unique_ptr<ceres::CostFunction> cost(
      CreateBeadReprojectionCost(Eigen::Vector2d(1, 1), s.distance_m, false, false));
  const double* blocks[] = {s.intrinsics, s.fixed_point, s.direction};
  double residuals[2];
  EXPECT_FALSE(cost->Evaluate(blocks, residuals, nullptr));
  s.distance_m = 1.0;
  std::unique_ptr<ceres::CostFunction> in_front(
      CreateBeadReprojectionCost(Eigen::Vector2d(1, 1), s.distance_m, false, false));
  EXPECT_TRUE(in_front->Evaluate(blocks, residuals, nullptr));
}

}  // namespace
}  // namespace plumb
