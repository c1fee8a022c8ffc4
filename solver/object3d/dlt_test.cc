// SPDX-License-Identifier: Apache-2.0
// Tests of the DLT of P and its decomposition: exact recovery on noiseless points, the
// chapter's printed P of section 2.3.6 (and where its printed numbers differ from it), and the
// refusal of coplanar or too few points.
#include "solver/object3d/dlt.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "solver/math/constants.h"

namespace plumb {
namespace {

// The projection matrix printed in section 2.3.6.
ProjectionMatrix ChapterP(double p24 = 1.075646e+01) {
  ProjectionMatrix p;
  p << 7.025659e-01, -2.861189e-02, -5.377696e-01, 6.241890e+01,  //
      2.077632e-01, 1.265804e+00, 1.591456e-01, p24,              //
      4.634764e-04, -5.282382e-05, 4.255347e-04, 1.0;
  return p;
}

// The INRIA-like apparatus: two orthogonal checkered planes, 128 corners (metres).
std::vector<Eigen::Vector3d> TwoPlaneTarget() {
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < 8; ++i) {
    for (int j = 0; j < 8; ++j) {
      pts.emplace_back(0.02 + 0.03 * i, 0.0, 0.02 + 0.03 * j);
      pts.emplace_back(0.0, 0.02 + 0.03 * i, 0.02 + 0.03 * j);
    }
  }
  return pts;
}

CameraIntrinsics SkewedCamera() {
  CameraIntrinsics k;
  k.fx = 1380.0;
  k.fy = 2032.5;
  k.skew = 1.7;
  k.cx = 246.5;
  k.cy = 243.7;
  return k;
}

Rigid3d TestPose() {
  const Eigen::Quaterniond q(
      Eigen::AngleAxisd(0.83, Eigen::Vector3d(-0.086, -0.994, 0.062).normalized()));
  return Rigid3d(q, Eigen::Vector3d(-0.05, -0.1, 1.2));
}

TEST(Dlt, NoiselessPointsGiveTheCameraExactly) {
  const CameraIntrinsics k = SkewedCamera();
  const Rigid3d pose = TestPose();
  const auto target = TwoPlaneTarget();
  std::vector<Eigen::Vector2d> uv;
  for (const auto& x : target) {
    Eigen::Vector2d px;
    ASSERT_TRUE(k.Project(pose * x, &px));
    uv.push_back(px);
  }
  for (bool normalize : {true, false}) {
    DltOptions options;
    options.normalize = normalize;
    auto dlt = EstimateProjectionDlt(target, uv, options);
    ASSERT_TRUE(dlt.ok()) << dlt.status().ToString();
    EXPECT_LT(dlt->rms_px, 1e-7);
    auto d = DecomposeProjectionMatrix(dlt->p);
    ASSERT_TRUE(d.ok()) << d.status().ToString();
    EXPECT_NEAR(d->intrinsics.fx, k.fx, 1e-9 * k.fx);
    EXPECT_NEAR(d->intrinsics.fy, k.fy, 1e-9 * k.fy);
    EXPECT_NEAR(d->intrinsics.skew, k.skew, 1e-9 * k.fx);
    EXPECT_NEAR(d->intrinsics.cx, k.cx, 1e-9 * k.fx);
    EXPECT_NEAR(d->intrinsics.cy, k.cy, 1e-9 * k.fx);
    EXPECT_LT(d->cam_from_world.rotation.angularDistance(pose.rotation), 1e-9);
    EXPECT_LT((d->cam_from_world.translation - pose.translation).norm(), 1e-9);
    EXPECT_LT(d->orthogonality_error, 1e-9);
  }
  // Any scale and sign of P decompose to the same camera.
  auto d = DecomposeProjectionMatrix(-42.0 * ComposeProjectionMatrix(k, pose));
  ASSERT_TRUE(d.ok());
  EXPECT_NEAR(d->intrinsics.fx, k.fx, 1e-9 * k.fx);
  EXPECT_LT((d->cam_from_world.translation - pose.translation).norm(), 1e-9);
}

TEST(Dlt, ChapterProjectionMatrixDecomposesToThePrintedCamera) {
  auto d = DecomposeProjectionMatrix(ChapterP());
  ASSERT_TRUE(d.ok()) << d.status().ToString();
  const CameraIntrinsics& k = d->intrinsics;
  // Printed: alpha = 1380.12, beta = 2032.57, gamma ~ 0, u0 = 246.52, v0 = 243.68.
  EXPECT_NEAR(k.fx, 1380.12, 0.005);
  EXPECT_NEAR(k.fy, 2032.57, 0.005);
  EXPECT_LT(std::abs(k.skew), 0.5);  // 0.264: gamma / alpha = 2e-4, "90 degrees".
  EXPECT_NEAR(k.cy, 243.68, 0.005);
  EXPECT_NEAR(k.fx / k.fy, 0.679, 0.0005);
  // u0 comes out 246.549, not the printed 246.52; rounding P to its 7 printed digits moves u0
  // by well under 0.01 (below), so the printed u0 is not this P's.
  EXPECT_NEAR(k.cx, 246.549, 0.001);
  // Printed: axis [-0.08573, -0.99438, 0.0621], angle 47.7 degrees.
  EXPECT_LT((d->rotation_axis - Eigen::Vector3d(-0.08573, -0.99438, 0.0621)).norm(), 2e-4);
  EXPECT_NEAR(d->rotation_angle_rad * 180.0 / kPi, 47.7, 0.05);
  EXPECT_LT(d->orthogonality_error, 1e-5);
  // Printed t = [-211.28, -106.06, 1583.75] mm. t_z agrees, but t_x is -211.26 and t_y is
  // -181.49. The printed t is, to every printed digit, that of p24 = 1.075646e+02 (ten times
  // the printed p24; t_x moves through the skew, gamma dt_y / alpha): the typo is P's exponent.
  const Eigen::Vector3d t = d->cam_from_world.translation;
  EXPECT_NEAR(t.x(), -211.26, 0.005);
  EXPECT_NEAR(t.y(), -181.49, 0.005);
  EXPECT_NEAR(t.z(), 1583.75, 0.005);
  auto d10 = DecomposeProjectionMatrix(ChapterP(1.075646e+02));
  ASSERT_TRUE(d10.ok());
  EXPECT_NEAR(d10->cam_from_world.translation.x(), -211.28, 0.005);
  EXPECT_NEAR(d10->cam_from_world.translation.y(), -106.06, 0.005);
  EXPECT_NEAR(d10->cam_from_world.translation.z(), 1583.75, 0.005);
  EXPECT_NEAR(d10->intrinsics.fx, k.fx, 1e-9);  // The last column does not touch A or R.
}

TEST(Dlt, RoundingOfThePrintedMatrixMovesTheIntrinsicsByLessThanAHundredthOfAPixel) {
  const ProjectionMatrix p = ChapterP();
  auto base = DecomposeProjectionMatrix(p);
  ASSERT_TRUE(base.ok());
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> half_digit(-0.5e-6, 0.5e-6);  // 7 significant digits.
  double worst_u0 = 0.0, worst_alpha = 0.0;
  for (int trial = 0; trial < 200; ++trial) {
    ProjectionMatrix q = p;
    for (int r = 0; r < 3; ++r) {
      for (int c = 0; c < 4; ++c) {
        if (r == 2 && c == 3) continue;  // Printed as the exact 1.
        q(r, c) *= 1.0 + half_digit(rng);
      }
    }
    auto d = DecomposeProjectionMatrix(q);
    ASSERT_TRUE(d.ok());
    worst_u0 = std::max(worst_u0, std::abs(d->intrinsics.cx - base->intrinsics.cx));
    worst_alpha = std::max(worst_alpha, std::abs(d->intrinsics.fx - base->intrinsics.fx));
  }
  EXPECT_LT(worst_u0, 0.01);
  EXPECT_LT(worst_alpha, 0.01);
}

TEST(Dlt, CoplanarOrTooFewPointsAreRefused) {
  const CameraIntrinsics k = SkewedCamera();
  const Rigid3d pose = TestPose();
  std::vector<Eigen::Vector3d> plane;
  std::vector<Eigen::Vector2d> uv;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) {
      plane.emplace_back(0.03 * i, 0.03 * j, 0.0);
      Eigen::Vector2d px;
      ASSERT_TRUE(k.Project(pose * plane.back(), &px));
      uv.push_back(px);
    }
  }
  auto coplanar = EstimateProjectionDlt(plane, uv);
  ASSERT_FALSE(coplanar.ok());
  EXPECT_EQ(coplanar.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(coplanar.status().message().find("coplanar"), std::string::npos)
      << coplanar.status().message();
  EXPECT_NE(coplanar.status().message().find("calibrate-plane"), std::string::npos);

  const std::vector<Eigen::Vector3d> target = TwoPlaneTarget();
  std::vector<Eigen::Vector3d> five(target.begin(), target.begin() + 5);
  std::vector<Eigen::Vector2d> five_uv(uv.begin(), uv.begin() + 5);
  auto few = EstimateProjectionDlt(five, five_uv);
  ASSERT_FALSE(few.ok());
  EXPECT_NE(few.status().message().find("at least 6"), std::string::npos);
}

}  // namespace
}  // namespace plumb
