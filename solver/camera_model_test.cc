// SPDX-License-Identifier: Apache-2.0
// The camera model against OpenCV's projectPoints, and undistortion as its inverse.
#include "solver/camera_model.h"

#include <gtest/gtest.h>

#include <opencv2/calib3d.hpp>
#include <random>
#include <vector>

namespace plumb {
namespace {

CameraIntrinsics TestCamera() {
  CameraIntrinsics c;
  c.fx = 1210.5;
  c.fy = 1198.25;
  c.cx = 643.2;
  c.cy = 508.9;
  c.dist = {-0.21, 0.09, 0.0012, -0.0007, -0.015};
  return c;
}

TEST(CameraModel, ProjectMatchesOpenCvProjectPoints) {
  const CameraIntrinsics cam = TestCamera();
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> xy(-1.2, 1.2), z(1.5, 6.0);
  std::vector<cv::Point3d> points;
  points.reserve(500);
  for (int i = 0; i < 500; ++i) points.emplace_back(xy(rng), xy(rng), z(rng));
  const cv::Matx33d K(cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  const std::vector<double> dist(cam.dist.begin(), cam.dist.end());
  std::vector<cv::Point2d> expected;
  cv::projectPoints(points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, dist, expected);
  for (size_t i = 0; i < points.size(); ++i) {
    Eigen::Vector2d px;
    ASSERT_TRUE(cam.Project({points[i].x, points[i].y, points[i].z}, &px));
    EXPECT_NEAR(px.x(), expected[i].x, 1e-6);
    EXPECT_NEAR(px.y(), expected[i].y, 1e-6);
  }
}

TEST(CameraModel, SkewEntersAsInZhangsMatrixA) {
  CameraIntrinsics cam;
  cam.fx = 1000;
  cam.fy = 900;
  cam.cx = 320;
  cam.cy = 240;
  cam.skew = 3.5;
  const Eigen::Vector3d X(0.2, -0.1, 2.0);
  Eigen::Vector2d px;
  ASSERT_TRUE(cam.Project(X, &px));
  const Eigen::Vector3d h = cam.K() * X;
  EXPECT_NEAR(px.x(), h.x() / h.z(), 1e-9);
  EXPECT_NEAR(px.y(), h.y() / h.z(), 1e-9);
}

TEST(CameraModel, UnprojectInvertsProject) {
  CameraIntrinsics cam = TestCamera();
  cam.skew = 0.8;
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> xy(-0.6, 0.6);
  for (int i = 0; i < 1000; ++i) {
    const Eigen::Vector3d X(xy(rng), xy(rng), 1.0);
    Eigen::Vector2d px, n;
    ASSERT_TRUE(cam.Project(X, &px));
    ASSERT_TRUE(cam.Unproject(px, &n));
    EXPECT_NEAR(n.x(), X.x(), 1e-10);
    EXPECT_NEAR(n.y(), X.y(), 1e-10);
  }
}

TEST(CameraModel, PointBehindCameraIsNotProjected) {
  const CameraIntrinsics cam = TestCamera();
  Eigen::Vector2d px;
  EXPECT_FALSE(cam.Project({0.1, 0.1, -1.0}, &px));
  EXPECT_FALSE(cam.Project({0.1, 0.1, 0.0}, &px));
}

TEST(CameraModel, DistortionModelNames) {
  std::array<bool, kNumDistortionParams> e{};
  ASSERT_TRUE(ParseDistortionModel("none", &e));
  EXPECT_EQ(e, (std::array<bool, 5>{false, false, false, false, false}));
  ASSERT_TRUE(ParseDistortionModel("k1k2", &e));
  EXPECT_EQ(e, (std::array<bool, 5>{true, true, false, false, false}));
  ASSERT_TRUE(ParseDistortionModel("full", &e));
  EXPECT_EQ(DistortionModelName(e), "full");
  ASSERT_TRUE(ParseDistortionModel("k1,p1,p2", &e));
  EXPECT_EQ(e, (std::array<bool, 5>{true, false, true, true, false}));
  EXPECT_EQ(DistortionModelName(e), "k1,p1,p2");
  EXPECT_FALSE(ParseDistortionModel("fisheye", &e));
  EXPECT_FALSE(ParseDistortionModel("k1,k1", &e));
  EXPECT_FALSE(ParseDistortionModel("", &e));
}

TEST(CameraModel, DistortionPresetsRoundTripInOrder) {
  EXPECT_EQ(DistortionPresetNames(),
            (std::vector<std::string>{"none", "k1", "k1k2", "k1k2k3", "k1k2p1p2", "full"}));
  for (const DistortionPreset& p : DistortionPresets()) {
    std::array<bool, kNumDistortionParams> e{};
    ASSERT_TRUE(ParseDistortionModel(p.name, &e)) << p.name;
    EXPECT_EQ(e, p.estimate) << p.name;
    EXPECT_EQ(DistortionModelName(e), p.name);
  }
  // Each coefficient alone is named by its own name (k1 is also a preset).
  for (int d = 0; d < kNumDistortionParams; ++d) {
    std::array<bool, kNumDistortionParams> e{};
    e[d] = true;
    EXPECT_EQ(DistortionModelName(e), kDistortionParamNames[d]);
  }
}

}  // namespace
}  // namespace plumb
