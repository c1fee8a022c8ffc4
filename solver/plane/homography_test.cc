// SPDX-License-Identifier: Apache-2.0
// Tests of the plane-to-image homography: exact recovery on noiseless points, the ML refinement
// against the DLT on noisy points, the autodiff Jacobian of the residual, and bad input.
#include "solver/plane/homography.h"

#include <ceres/gradient_checker.h>
#include <gtest/gtest.h>

#include <memory>
#include <random>

#include "solver/plane/plane_test_util.h"

namespace plumb {
namespace {

Eigen::Matrix3d TrueHomography(const CameraIntrinsics& k, const Rigid3d& pose) {
  Eigen::Matrix3d rt;
  const Eigen::Matrix3d r = pose.RotationMatrix();
  rt << r.col(0), r.col(1), pose.translation;
  const Eigen::Matrix3d h = k.K() * rt;
  return h / h.norm() * (h(2, 2) < 0 ? -1.0 : 1.0);
}

TEST(Homography, NoiselessPointsGiveTheExactHomography) {
  const CameraIntrinsics camera = plane_test::TestCamera(false);
  const auto board = plane_test::TestBoard();
  const auto poses = plane_test::TestPoses(6, 3, board);
  const auto views = plane_test::RenderViews(camera, board, poses, 0.0, 1);
  for (size_t i = 0; i < views.size(); ++i) {
    for (bool normalize : {true, false}) {
      HomographyOptions options;
      options.normalize = normalize;
      options.refine = false;
      auto h = EstimateHomography(board, views[i].uv, options);
      ASSERT_TRUE(h.ok()) << h.status().ToString();
      EXPECT_LT((h->image_from_board - TrueHomography(camera, poses[i])).norm(), 1e-9);
      EXPECT_LT(h->rms_px, 1e-8);
    }
  }
}

TEST(Homography, MaximumLikelihoodBeatsTheDltOnNoisyPoints) {
  const CameraIntrinsics camera = plane_test::TestCamera(false);
  const auto board = plane_test::TestBoard();
  const auto poses = plane_test::TestPoses(10, 5, board);
  const auto views = plane_test::RenderViews(camera, board, poses, 0.5, 2);
  for (const auto& v : views) {
    HomographyOptions dlt;
    dlt.refine = false;
    auto a = EstimateHomography(board, v.uv, dlt);
    auto b = EstimateHomography(board, v.uv);
    ASSERT_TRUE(a.ok() && b.ok());
    EXPECT_LE(b->summary.final_cost, a->summary.final_cost + 1e-12);
    // The ML residual of 54 points and 8 parameters, per point (two coordinates of sd 0.5):
    // rms ~ 0.5 sqrt(2 (108 - 8) / 108).
    EXPECT_NEAR(b->rms_px, 0.5 * std::sqrt(2.0 * 100.0 / 108.0), 0.5 * 4.0 / std::sqrt(100.0));
  }
}

TEST(Homography, AutodiffJacobianMatchesFiniteDifferences) {
  const Eigen::Vector2d board(0.1, 0.05), observed(300.0, 200.0);
  std::unique_ptr<ceres::CostFunction> cost(HomographyReprojectionError::Create(board, observed));
  double h[9] = {800, 10, 320, -5, 790, 240, 0.01, 0.02, 1.0};
  const double* blocks[] = {h};
  ceres::NumericDiffOptions nd;
  const std::vector<const ceres::Manifold*>* no_manifolds = nullptr;
  ceres::GradientChecker checker(cost.get(), no_manifolds, nd);
  ceres::GradientChecker::ProbeResults results;
  EXPECT_TRUE(checker.Probe(blocks, 1e-7, &results)) << results.error_log;
}

TEST(Homography, BadInputIsRefusedWithTheReason) {
  std::vector<Eigen::Vector2d> board = {{0, 0}, {1, 0}, {0, 1}};
  std::vector<Eigen::Vector2d> image = {{0, 0}, {1, 0}, {0, 1}};
  auto few = EstimateHomography(board, image);
  ASSERT_FALSE(few.ok());
  EXPECT_NE(few.status().message().find("at least 4"), std::string::npos);

  board.push_back({1, 1});
  image.push_back({1, 1});
  image.pop_back();
  EXPECT_EQ(EstimateHomography(board, image).status().code(), StatusCode::kInvalidArgument);

  // Collinear board points leave H undetermined.
  std::vector<Eigen::Vector2d> line = {{0, 0}, {1, 0}, {2, 0}, {3, 0}, {4, 0}};
  std::vector<Eigen::Vector2d> line_image = {{10, 5}, {20, 6}, {30, 7}, {40, 8}, {50, 9}};
  auto collinear = EstimateHomography(line, line_image);
  ASSERT_FALSE(collinear.ok());
  EXPECT_NE(collinear.status().message().find("one line"), std::string::npos);
}

}  // namespace
}  // namespace plumb
