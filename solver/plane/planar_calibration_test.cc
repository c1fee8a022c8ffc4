// SPDX-License-Identifier: Apache-2.0
// Tests of the plane-based calibration (2.4): the closed form and every stage on noiseless
// views to 1e-9, the reported covariance against the Monte-Carlo spread, the distortion-model
// selection, and the refusals of degenerate and bad input.
#include "solver/plane/planar_calibration.h"

#include <gtest/gtest.h>

#include <cmath>

#include "solver/plane/plane_test_util.h"
#include "solver/zhang1d/zhang1d.h"

namespace plumb {
namespace {

using plane_test::TestCamera;
using plane_test::TestInput;

std::vector<Eigen::Matrix3d> TrueHomographies(const CameraIntrinsics& k,
                                              const std::vector<Rigid3d>& poses) {
  std::vector<Eigen::Matrix3d> hs;
  for (const Rigid3d& p : poses) {
    Eigen::Matrix3d rt;
    rt << p.RotationMatrix().col(0), p.RotationMatrix().col(1), p.translation;
    hs.push_back(k.K() * rt);
  }
  return hs;
}

TEST(PlanarClosedForm, ConicConstraintIsTheBilinearFormOfB) {
  CameraIntrinsics k = TestCamera(false);
  k.skew = 2.5;
  const Eigen::Matrix3d b = AbsoluteConic(k);
  Eigen::Matrix<double, 6, 1> bv;
  bv << b(0, 0), b(0, 1), b(1, 1), b(0, 2), b(1, 2), b(2, 2);
  Eigen::Matrix3d h;
  h << 1.5, -0.3, 300, 0.2, 1.1, 200, 1e-3, 2e-3, 1.0;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      const double direct = h.col(i).dot(b * h.col(j));
      EXPECT_NEAR(ConicConstraint(h, i, j).dot(bv), direct, 1e-12 * std::abs(direct) + 1e-18);
    }
  }
}

TEST(PlanarClosedForm, NoiselessHomographiesGiveTheIntrinsicsWithAndWithoutSkew) {
  for (double skew : {0.0, 3.0}) {
    CameraIntrinsics k = TestCamera(false);
    k.skew = skew;
    const auto poses = plane_test::TestPoses(5, 11, plane_test::TestBoard());
    const Eigen::Matrix3d norm = [] {
      Eigen::Matrix3d n;
      n << 1.0 / 400, 0, -0.8, 0, 1.0 / 400, -0.6, 0, 0, 1;
      return n;
    }();
    auto cf = ClosedFormFromHomographies(TrueHomographies(k, poses), skew == 0.0, norm);
    ASSERT_TRUE(cf.ok()) << cf.status().ToString();
    EXPECT_NEAR(cf->intrinsics.fx, k.fx, 1e-9 * k.fx);
    EXPECT_NEAR(cf->intrinsics.fy, k.fy, 1e-9 * k.fy);
    EXPECT_NEAR(cf->intrinsics.cx, k.cx, 1e-9 * k.fx);
    EXPECT_NEAR(cf->intrinsics.cy, k.cy, 1e-9 * k.fx);
    EXPECT_NEAR(cf->intrinsics.skew, k.skew, 1e-9 * k.fx);
    // The pose of every view from its homography.
    const auto hs = TrueHomographies(k, poses);
    for (size_t i = 0; i < poses.size(); ++i) {
      const Rigid3d p = PoseFromHomography(k.K(), hs[i] * (i % 2 ? -3.0 : 0.5));
      EXPECT_LT(p.rotation.angularDistance(poses[i].rotation), 1e-9);
      EXPECT_LT((p.translation - poses[i].translation).norm(), 1e-9);
    }
  }
}

TEST(PlanarClosedForm, TwoViewsUseTheSkewlessConstraint) {
  const CameraIntrinsics k = TestCamera(false);
  const auto poses = plane_test::TestPoses(2, 13, plane_test::TestBoard());
  auto cf = ClosedFormFromHomographies(TrueHomographies(k, poses), false);
  ASSERT_TRUE(cf.ok()) << cf.status().ToString();
  EXPECT_NEAR(cf->intrinsics.fx, k.fx, 1e-7 * k.fx);
  EXPECT_NEAR(cf->intrinsics.fy, k.fy, 1e-7 * k.fy);
  EXPECT_NEAR(cf->intrinsics.cx, k.cx, 1e-7 * k.fx);
  EXPECT_NEAR(cf->intrinsics.cy, k.cy, 1e-7 * k.fx);
  EXPECT_EQ(cf->intrinsics.skew, 0.0);
}

TEST(PlanarCalibration, NoiselessViewsAreRecoveredExactly) {
  const CameraIntrinsics truth = TestCamera(true);
  const PlanarInput input = TestInput(truth, 8, 0.0, 21);
  auto r = CalibratePlanar(input);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->summary.success) << r->summary.message;
  EXPECT_NEAR(r->intrinsics.fx, truth.fx, 1e-9 * truth.fx);
  EXPECT_NEAR(r->intrinsics.fy, truth.fy, 1e-9 * truth.fy);
  EXPECT_NEAR(r->intrinsics.cx, truth.cx, 1e-9 * truth.fx);
  EXPECT_NEAR(r->intrinsics.cy, truth.cy, 1e-9 * truth.fx);
  EXPECT_NEAR(r->intrinsics.dist[kK1], truth.dist[kK1], 1e-9);
  EXPECT_NEAR(r->intrinsics.dist[kK2], truth.dist[kK2], 1e-9);
  EXPECT_LT(r->rms_px, 1e-8);
  EXPECT_EQ(r->num_views, 8);
  const auto poses = plane_test::TestPoses(8, 21, input.board_points);
  for (int i = 0; i < 8; ++i) {
    EXPECT_LT(r->cam_from_board[i].rotation.angularDistance(poses[i].rotation), 1e-9);
    EXPECT_LT((r->cam_from_board[i].translation - poses[i].translation).norm(), 1e-10);
  }
}

TEST(PlanarCalibration, ReportedStandardDeviationsMatchTheMonteCarloSpread) {
  const CameraIntrinsics truth = TestCamera(true);
  constexpr int kTrials = 60;
  constexpr double kSigma = 0.3;
  std::array<double, 6> sum{}, sum2{}, reported{};
  for (int t = 0; t < kTrials; ++t) {
    // The same poses, new noise: the spread the covariance describes.
    PlanarInput input = TestInput(truth, 10, 0.0, 5);
    input.views =
        plane_test::RenderViews(truth, input.board_points,
                                plane_test::TestPoses(10, 5, input.board_points), kSigma, 1000 + t);
    auto r = CalibratePlanar(input);
    ASSERT_TRUE(r.ok() && r->summary.success);
    const double est[6] = {r->intrinsics.fx, r->intrinsics.fy,        r->intrinsics.cx,
                           r->intrinsics.cy, r->intrinsics.dist[kK1], r->intrinsics.dist[kK2]};
    const double sd[6] = {
        r->covariance.intrinsics_stddev[kFx], r->covariance.intrinsics_stddev[kFy],
        r->covariance.intrinsics_stddev[kCx], r->covariance.intrinsics_stddev[kCy],
        r->covariance.distortion_stddev[kK1], r->covariance.distortion_stddev[kK2]};
    for (int p = 0; p < 6; ++p) {
      sum[p] += est[p];
      sum2[p] += est[p] * est[p];
      reported[p] += sd[p] / kTrials;
    }
    EXPECT_NEAR(r->sigma_px, kSigma, 4.0 * kSigma / std::sqrt(2.0 * 540.0));
  }
  const double truth_v[6] = {truth.fx, truth.fy, truth.cx, truth.cy, truth.dist[0], truth.dist[1]};
  for (int p = 0; p < 6; ++p) {
    const double mean = sum[p] / kTrials;
    const double empirical = std::sqrt((sum2[p] - kTrials * mean * mean) / (kTrials - 1));
    // The sample sd of 60 trials has a relative sd of 1 / sqrt(2 * 59) ~ 9 %: 3.5 of them.
    EXPECT_NEAR(reported[p] / empirical, 1.0, 3.5 / std::sqrt(2.0 * (kTrials - 1)))
        << "parameter " << p;
    // Unbiased within the standard error of the mean (4 sigma).
    EXPECT_NEAR(mean, truth_v[p], 4.0 * empirical / std::sqrt(kTrials)) << "parameter " << p;
  }
}

TEST(PlanarCalibration, DistortionSelectionPicksTheModelOfTheLens) {
  CameraIntrinsics pinhole = TestCamera(false);
  PlanarCalibrationOptions options;
  options.select_distortion = true;
  options.estimate_distortion = {true, true, true, true, false};
  auto r = CalibratePlanar(TestInput(pinhole, 10, 0.2, 8), options);
  ASSERT_TRUE(r.ok() && r->summary.success);
  EXPECT_EQ(r->distortion_model, "none") << r->distortion_selection;
  EXPECT_EQ(r->distortion_candidates.size(), 4u);

  // k2 large enough to show within the board's radius (r <= ~0.3: k2 r^5 f ~ 1 px >> noise);
  // the test lens's k2 = 0.08 would move corners by ~0.1 px, which 0.2 px noise hides (then
  // k1 is the right choice, and the selection makes it).
  CameraIntrinsics lens = TestCamera(true);
  lens.dist[kK2] = 0.8;
  auto s = CalibratePlanar(TestInput(lens, 10, 0.05, 8), options);
  ASSERT_TRUE(s.ok() && s->summary.success);
  EXPECT_EQ(s->distortion_model, "k1k2") << s->distortion_selection;
  EXPECT_NE(s->distortion_selection.find("selected k1k2"), std::string::npos);
}

TEST(PlanarCalibration, FewerThanTwoUsableViewsIsRefused) {
  PlanarInput input = TestInput(TestCamera(true), 3, 0.1, 4);
  input.views[1].point_ids.resize(3);
  input.views[1].uv.resize(3);
  input.views.pop_back();
  auto r = CalibratePlanar(input);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("1 usable view(s) of 2"), std::string::npos)
      << r.status().message();
  EXPECT_NE(r.status().message().find("view1"), std::string::npos) << r.status().message();
}

TEST(PlanarCalibration, ParallelViewsAreRefusedAsDegenerate) {
  // Boards that differ by translations and turns about their normal: all parallel (2.4.3).
  const CameraIntrinsics truth = TestCamera(true);
  PlanarInput input = TestInput(truth, 1, 0.0, 4);
  const Rigid3d base = plane_test::TestPoses(1, 4, input.board_points)[0];
  std::vector<Rigid3d> poses;
  for (int i = 0; i < 5; ++i) {
    const Eigen::Quaterniond spin(Eigen::AngleAxisd(0.2 * i, Eigen::Vector3d::UnitZ()));
    poses.emplace_back(base.rotation * spin,
                       base.translation + Eigen::Vector3d(0.01 * i, -0.01 * i, 0.03 * i));
  }
  input.views = plane_test::RenderViews(truth, input.board_points, poses, 0.1, 3);
  auto r = CalibratePlanar(input);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r.status().message().find("parallel"), std::string::npos) << r.status().message();
  EXPECT_NE(r.status().message().find("2.4.3"), std::string::npos);
}

TEST(PlanarCalibration, MalformedInputAndOptionsAreInvalidArguments) {
  PlanarInput input = TestInput(TestCamera(true), 4, 0.1, 4);
  input.views[2].point_ids[0] = 999;
  auto r = CalibratePlanar(input);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("view2"), std::string::npos);

  PlanarCalibrationOptions bad;
  bad.distortion_test_level = 2.0;
  EXPECT_EQ(CalibratePlanar(TestInput(TestCamera(true), 4, 0.1, 4), bad).status().code(),
            StatusCode::kInvalidArgument);
}

TEST(PlanarCalibration, CalibrationHasTheCameraFrameAsWorld) {
  const PlanarInput input = TestInput(TestCamera(true), 6, 0.2, 9);
  auto r = CalibratePlanar(input);
  ASSERT_TRUE(r.ok() && r->summary.success);
  const Calibration c = MakePlanarCalibration(input, *r);
  ASSERT_EQ(c.cameras.size(), 1u);
  EXPECT_TRUE(c.success);
  EXPECT_TRUE(c.cameras[0].calibrated);
  EXPECT_EQ(c.cameras[0].cam_from_world.translation.norm(), 0.0);
  EXPECT_EQ(c.cameras[0].intrinsics_stddev[kFx], r->covariance.intrinsics_stddev[kFx]);
  EXPECT_NE(c.world_frame.find("frame of camera 'cam'"), std::string::npos);
  EXPECT_EQ(c.num_instants, 6);
}

}  // namespace
}  // namespace plumb
