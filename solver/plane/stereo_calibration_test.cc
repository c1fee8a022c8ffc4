// SPDX-License-Identifier: Apache-2.0
// Tests of the stereo calibration (2.30): the relative pose from exact views, noiseless recovery
// to 1e-9, the reported baseline and relative-rotation standard deviations against the
// Monte-Carlo spread, views seen by one camera only, and CALIB.json's two cameras.
#include "solver/plane/stereo_calibration.h"

#include <gtest/gtest.h>

#include <cmath>

#include "solver/plane/plane_test_util.h"

namespace plumb {
namespace {

const Rigid3d kRightFromLeft(
    Eigen::Quaterniond(Eigen::AngleAxisd(-0.08, Eigen::Vector3d(0.1, 1, 0.05).normalized())),
    Eigen::Vector3d(-0.12, 0.003, 0.01));

CameraIntrinsics RightCamera() {
  CameraIntrinsics k = plane_test::TestCamera(true);
  k.fx = 825.0;
  k.fy = 803.0;
  k.cx = 318.0;
  k.cy = 241.0;
  k.dist = {-0.18, 0.05, 0.0, 0.0, 0.0};
  return k;
}

StereoInput MakeInput(double sigma, uint64_t seed, int views = 10) {
  StereoInput in;
  in.left = CameraInfo{"left", 640, 480};
  in.right = CameraInfo{"right", 640, 480};
  in.board_points = plane_test::TestBoard();
  // Boards centred between the cameras.
  std::vector<Rigid3d> poses = plane_test::TestPoses(views, 40, in.board_points);
  for (Rigid3d& p : poses) p.translation.x() += 0.06;
  std::vector<Rigid3d> right_poses;
  right_poses.reserve(poses.size());
  for (const Rigid3d& p : poses) right_poses.push_back(kRightFromLeft * p);
  in.left_views =
      plane_test::RenderViews(plane_test::TestCamera(true), in.board_points, poses, sigma, seed);
  in.right_views =
      plane_test::RenderViews(RightCamera(), in.board_points, right_poses, sigma, seed + 7);
  return in;
}

TEST(Stereo, RelativePoseFromExactViews) {
  std::vector<Rigid3d> left = plane_test::TestPoses(4, 2, plane_test::TestBoard()), right;
  for (const Rigid3d& p : left) right.push_back(kRightFromLeft * p);
  const Rigid3d rel = RelativePoseFromViews(left, right);
  EXPECT_LT(rel.rotation.angularDistance(kRightFromLeft.rotation), 1e-12);
  EXPECT_LT((rel.translation - kRightFromLeft.translation).norm(), 1e-12);
}

TEST(Stereo, NoiselessPairIsRecoveredExactly) {
  auto r = CalibrateStereo(MakeInput(0.0, 1));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->summary.success) << r->summary.message;
  EXPECT_NEAR(r->left.fx, plane_test::TestCamera(true).fx, 1e-9 * 800);
  EXPECT_NEAR(r->right.fx, RightCamera().fx, 1e-9 * 800);
  EXPECT_NEAR(r->right.dist[kK1], RightCamera().dist[kK1], 1e-9);
  EXPECT_LT(r->right_from_left.rotation.angularDistance(kRightFromLeft.rotation), 1e-10);
  EXPECT_LT((r->right_from_left.translation - kRightFromLeft.translation).norm(), 1e-10);
  EXPECT_NEAR(r->baseline_m, kRightFromLeft.translation.norm(), 1e-10);
  EXPECT_EQ(r->num_pairs_both, 10);
}

TEST(Stereo, ReportedBaselineAndRotationDeviationsMatchTheMonteCarloSpread) {
  constexpr int kTrials = 50;
  double sum = 0.0, sum2 = 0.0, reported_baseline = 0.0;
  Eigen::Vector3d rot_sum2 = Eigen::Vector3d::Zero(), rot_reported = Eigen::Vector3d::Zero();
  for (int t = 0; t < kTrials; ++t) {
    auto r = CalibrateStereo(MakeInput(0.3, 500 + 3 * t));
    ASSERT_TRUE(r.ok() && r->summary.success);
    sum += r->baseline_m;
    sum2 += r->baseline_m * r->baseline_m;
    reported_baseline += r->baseline_stddev_m / kTrials;
    // The rotation error as a small rotation on the left: R_est = exp([w]) R_true.
    const Eigen::AngleAxisd err(r->right_from_left.rotation * kRightFromLeft.rotation.conjugate());
    const Eigen::Vector3d w = err.angle() * err.axis();
    rot_sum2 += w.cwiseProduct(w);
    rot_reported += r->right_from_left_covariance.diagonal().head<3>().cwiseSqrt() / kTrials;
  }
  const double mean = sum / kTrials;
  const double empirical = std::sqrt((sum2 - kTrials * mean * mean) / (kTrials - 1));
  const double tol = 3.5 / std::sqrt(2.0 * (kTrials - 1));
  EXPECT_NEAR(reported_baseline / empirical, 1.0, tol);
  EXPECT_NEAR(mean, kRightFromLeft.translation.norm(), 4.0 * empirical / std::sqrt(kTrials));
  for (int a = 0; a < 3; ++a) {
    // About the true rotation (mean zero): kTrials degrees of freedom.
    const double rot_empirical = std::sqrt(rot_sum2(a) / kTrials);
    EXPECT_NEAR(rot_reported(a) / rot_empirical, 1.0, 3.5 / std::sqrt(2.0 * kTrials)) << a;
  }
}

TEST(Stereo, ViewsSeenByOneCameraStillCount) {
  StereoInput in = MakeInput(0.2, 9);
  in.right_views[3] = PlanarView{"right3", {}, {}};  // The board not found on the right.
  in.left_views[6] = PlanarView{"left6", {}, {}};
  auto r = CalibrateStereo(in);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->summary.success) << r->summary.message;
  EXPECT_EQ(r->num_pairs_both, 8);
  EXPECT_EQ(r->left_observations, 9 * 54);
  EXPECT_EQ(r->right_observations, 9 * 54);
  EXPECT_NEAR(r->baseline_m, kRightFromLeft.translation.norm(), 6.0 * r->baseline_stddev_m);
}

TEST(Stereo, CalibrationHasTheLeftCameraAsWorld) {
  const StereoInput in = MakeInput(0.2, 3);
  auto r = CalibrateStereo(in);
  ASSERT_TRUE(r.ok() && r->summary.success);
  const Calibration c = MakeStereoCalibration(in, *r);
  ASSERT_EQ(c.cameras.size(), 2u);
  EXPECT_EQ(c.cameras[0].camera.id, "left");
  EXPECT_EQ(c.cameras[1].camera.id, "right");
  EXPECT_EQ(c.cameras[0].cam_from_world.translation.norm(), 0.0);
  EXPECT_LT((c.cameras[1].cam_from_world.translation - r->right_from_left.translation).norm(),
            1e-15);
  EXPECT_GT(c.cameras[1].pose_covariance(3, 3), 0.0);
  EXPECT_EQ(c.cameras[0].pose_covariance.norm(), 0.0);
}

TEST(Stereo, MismatchedPairCountsAndNoSharedPairAreRefused) {
  StereoInput in = MakeInput(0.2, 3);
  in.right_views.pop_back();
  auto r = CalibrateStereo(in);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("paired by order"), std::string::npos);

  StereoInput disjoint = MakeInput(0.2, 4);
  for (size_t i = 0; i < disjoint.left_views.size(); ++i) {
    (i % 2 ? disjoint.left_views[i] : disjoint.right_views[i]) = PlanarView{"none", {}, {}};
  }
  auto d = CalibrateStereo(disjoint);
  ASSERT_FALSE(d.ok());
  EXPECT_NE(d.status().message().find("no pair shows the board to both"), std::string::npos)
      << d.status().message();
}

}  // namespace
}  // namespace plumb
