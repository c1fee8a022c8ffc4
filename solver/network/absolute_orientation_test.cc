// SPDX-License-Identifier: Apache-2.0
// Absolute orientation: exact recovery, scale, weights, planar sets and refusal of degenerate sets.
#include "solver/network/absolute_orientation.h"

#include <gtest/gtest.h>

#include <random>

namespace plumb {
namespace {

Rigid3d RandomPose(std::mt19937* rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  Eigen::Quaterniond q(g(*rng), g(*rng), g(*rng), g(*rng));
  return Rigid3d(q.normalized(), Eigen::Vector3d(g(*rng), g(*rng), g(*rng)) * 3.0);
}

double RotationAngle(const Eigen::Quaterniond& a, const Eigen::Quaterniond& b) {
  return a.angularDistance(b);
}

TEST(AbsoluteOrientation, RecoversRigidTransformExactly) {
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-2.0, 2.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Rigid3d truth = RandomPose(&rng);
    std::vector<Eigen::Vector3d> a, b;
    for (int i = 0; i < 10; ++i) {
      a.emplace_back(u(rng), u(rng), u(rng));
      b.push_back(truth * a.back());
    }
    auto result = EstimateAbsoluteOrientation(a, b);
    ASSERT_TRUE(result.ok()) << result.status().ToString();
    EXPECT_LT(RotationAngle(result->b_from_a.rotation, truth.rotation), 1e-12);
    EXPECT_LT((result->b_from_a.translation - truth.translation).norm(), 1e-12);
    EXPECT_DOUBLE_EQ(result->scale, 1.0);
    EXPECT_LT(result->rms, 1e-12);
  }
}

TEST(AbsoluteOrientation, RecoversScaleWhenAsked) {
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Rigid3d truth = RandomPose(&rng);
  const double scale = 2.75;
  std::vector<Eigen::Vector3d> a, b;
  for (int i = 0; i < 6; ++i) {
    a.emplace_back(u(rng), u(rng), u(rng));
    b.push_back(scale * (truth.rotation * a.back()) + truth.translation);
  }
  AbsoluteOrientationOptions options;
  options.estimate_scale = true;
  auto result = EstimateAbsoluteOrientation(a, b, {}, options);
  ASSERT_TRUE(result.ok());
  EXPECT_NEAR(result->scale, scale, 1e-12);
  EXPECT_LT(RotationAngle(result->b_from_a.rotation, truth.rotation), 1e-12);
  EXPECT_LT((result->b_from_a.translation - truth.translation).norm(), 1e-11);
  // Without scale estimation the fit is a rotation and cannot absorb the scale.
  auto rigid = EstimateAbsoluteOrientation(a, b);
  ASSERT_TRUE(rigid.ok());
  EXPECT_DOUBLE_EQ(rigid->scale, 1.0);
  EXPECT_GT(rigid->rms, 0.1);
}

TEST(AbsoluteOrientation, PlanarPointsGiveARotationNotAReflection) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Rigid3d truth = RandomPose(&rng);
  std::vector<Eigen::Vector3d> a, b;
  for (int i = 0; i < 8; ++i) {
    a.emplace_back(u(rng), u(rng), 0.0);  // All in the plane z = 0.
    b.push_back(truth * a.back());
  }
  auto result = EstimateAbsoluteOrientation(a, b);
  ASSERT_TRUE(result.ok());
  EXPECT_NEAR(result->b_from_a.RotationMatrix().determinant(), 1.0, 1e-12);
  EXPECT_LT(RotationAngle(result->b_from_a.rotation, truth.rotation), 1e-10);
}

TEST(AbsoluteOrientation, ZeroWeightIgnoresAGrossOutlier) {
  std::mt19937 rng(4);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  const Rigid3d truth = RandomPose(&rng);
  std::vector<Eigen::Vector3d> a, b;
  std::vector<double> w;
  for (int i = 0; i < 8; ++i) {
    a.emplace_back(u(rng), u(rng), u(rng));
    b.push_back(truth * a.back());
    w.push_back(1.0);
  }
  b[3] += Eigen::Vector3d(5, -4, 3);
  auto unweighted = EstimateAbsoluteOrientation(a, b);
  ASSERT_TRUE(unweighted.ok());
  EXPECT_GT(RotationAngle(unweighted->b_from_a.rotation, truth.rotation), 1e-3);
  w[3] = 0.0;
  auto weighted = EstimateAbsoluteOrientation(a, b, w);
  ASSERT_TRUE(weighted.ok());
  EXPECT_LT(RotationAngle(weighted->b_from_a.rotation, truth.rotation), 1e-12);
}

TEST(AbsoluteOrientation, NoisyFitErrorScalesWithNoise) {
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::normal_distribution<double> noise(0.0, 1e-3);
  const Rigid3d truth = RandomPose(&rng);
  std::vector<Eigen::Vector3d> a, b;
  for (int i = 0; i < 400; ++i) {
    a.emplace_back(u(rng), u(rng), u(rng));
    b.push_back(truth * a.back() + Eigen::Vector3d(noise(rng), noise(rng), noise(rng)));
  }
  auto result = EstimateAbsoluteOrientation(a, b);
  ASSERT_TRUE(result.ok());
  // rms of 3D residuals ~ sqrt(3) * sigma; the rotation error ~ sigma / (spread * sqrt(n)).
  EXPECT_NEAR(result->rms, std::sqrt(3.0) * 1e-3, 0.2e-3);
  EXPECT_LT(RotationAngle(result->b_from_a.rotation, truth.rotation), 5 * 1e-3 / std::sqrt(400.0));
}

TEST(AbsoluteOrientation, RefusesDegenerateAndMalformedInput) {
  std::vector<Eigen::Vector3d> a = {{0, 0, 0}, {1, 1, 1}, {2, 2, 2}, {3, 3, 3}};
  auto collinear = EstimateAbsoluteOrientation(a, a);
  ASSERT_FALSE(collinear.ok());
  EXPECT_EQ(collinear.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(collinear.status().message().find("one line"), std::string::npos);

  std::vector<Eigen::Vector3d> two = {{0, 0, 0}, {1, 0, 0}};
  EXPECT_EQ(EstimateAbsoluteOrientation(two, two).status().code(), StatusCode::kFailedPrecondition);

  std::vector<Eigen::Vector3d> three = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  EXPECT_EQ(EstimateAbsoluteOrientation(three, two).status().code(), StatusCode::kInvalidArgument);
  auto bad = three;
  bad[1].x() = std::nan("");
  EXPECT_EQ(EstimateAbsoluteOrientation(three, bad).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(EstimateAbsoluteOrientation(three, three, {1.0, -1.0, 1.0}).status().code(),
            StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace plumb
