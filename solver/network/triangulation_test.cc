// SPDX-License-Identifier: Apache-2.0
// Triangulation: exact recovery with distortion, noise consistent with the geometry, refusals.
#include "solver/network/triangulation.h"

#include <gtest/gtest.h>

#include <random>

#include "solver/math/constants.h"

namespace plumb {
namespace {

CameraIntrinsics Camera(double f) {
  CameraIntrinsics c;
  c.fx = f;
  c.fy = f * 1.01;
  c.cx = 640;
  c.cy = 512;
  c.dist = {-0.12, 0.05, 0.001, -0.0008, 0.0};
  return c;
}

// A camera at `center` looking at `target` (cam_from_world).
Rigid3d LookAt(const Eigen::Vector3d& center, const Eigen::Vector3d& target) {
  const Eigen::Vector3d z = (target - center).normalized();
  Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ());
  if (x.norm() < 1e-6) x = Eigen::Vector3d::UnitX();
  x.normalize();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r.row(0) = x;
  r.row(1) = y;
  r.row(2) = z;
  return Rigid3d(Eigen::Quaterniond(r), -(r * center));
}

struct Scene {
  std::vector<CameraIntrinsics> cameras;
  std::vector<Rigid3d> poses;
};

Scene Ring(int n) {
  Scene s;
  for (int i = 0; i < n; ++i) {
    const double a = 2.0 * kPi * i / n;
    s.cameras.push_back(Camera(1000.0 + 20.0 * i));
    s.poses.push_back(LookAt({3.0 * std::cos(a), 3.0 * std::sin(a), 1.0}, {0, 0, -0.5}));
  }
  return s;
}

std::vector<TriangulationView> Views(const Scene& s, const Eigen::Vector3d& x, double sigma,
                                     std::mt19937* rng) {
  std::normal_distribution<double> noise(0.0, sigma);
  std::vector<TriangulationView> views;
  for (size_t i = 0; i < s.cameras.size(); ++i) {
    TriangulationView v;
    v.intrinsics = &s.cameras[i];
    v.cam_from_world = s.poses[i];
    EXPECT_TRUE(s.cameras[i].Project(s.poses[i] * x, &v.pixel));
    v.pixel += Eigen::Vector2d(noise(*rng), noise(*rng));
    views.push_back(v);
  }
  return views;
}

TEST(Triangulation, RecoversPointExactlyWithDistortion) {
  const Scene s = Ring(5);
  std::mt19937 rng(1);
  std::uniform_real_distribution<double> u(-0.6, 0.6);
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector3d x(u(rng), u(rng), -0.5 + u(rng));
    auto result = TriangulatePoint(Views(s, x, 0.0, &rng));
    ASSERT_TRUE(result.ok()) << result.status().ToString();
    EXPECT_LT((result->point_in_world - x).norm(), 1e-9);
    EXPECT_LT(result->rms_px, 1e-6);
    EXPECT_EQ(result->num_views, 5);
  }
}

TEST(Triangulation, NoisyErrorMatchesTheGeometry) {
  // 8 cameras at ~3.3 m with f ~ 1000 px: one pixel is ~3.3 mm at the point; with sigma = 0.5 px
  // and 8 views the error per axis is ~ 0.5 * 3.3 mm / sqrt(8 / 2) ~ 0.8 mm. Assert the RMS over
  // 200 points stays within 2 mm and that the reprojection RMS is about the noise level.
  const Scene s = Ring(8);
  std::mt19937 rng(2);
  std::uniform_real_distribution<double> u(-0.5, 0.5);
  double sum_sq = 0.0, sum_rms = 0.0;
  const int n = 200;
  for (int trial = 0; trial < n; ++trial) {
    const Eigen::Vector3d x(u(rng), u(rng), -0.5 + u(rng));
    auto result = TriangulatePoint(Views(s, x, 0.5, &rng));
    ASSERT_TRUE(result.ok());
    sum_sq += (result->point_in_world - x).squaredNorm();
    sum_rms += result->rms_px;
  }
  EXPECT_LT(std::sqrt(sum_sq / n), 2e-3);
  EXPECT_GT(std::sqrt(sum_sq / n), 1e-4);  // Noise really entered.
  // E|r|^2 per view = 2 sigma^2 (2n - 3) / (2n) for 8 views.
  EXPECT_NEAR(sum_rms / n, 0.5 * std::sqrt(2.0 * 13.0 / 16.0), 0.1);
}

TEST(Triangulation, RefusesTooFewViewsParallelRaysAndPointsBehind) {
  const Scene s = Ring(4);
  std::mt19937 rng(3);
  const Eigen::Vector3d x(0.1, 0.2, -0.4);
  auto views = Views(s, x, 0.0, &rng);
  auto one = TriangulatePoint({views[0]});
  ASSERT_FALSE(one.ok());
  EXPECT_EQ(one.status().code(), StatusCode::kFailedPrecondition);

  // Two cameras 1 mm apart see the point along the same ray.
  Scene close;
  close.cameras = {Camera(1000), Camera(1000)};
  close.poses = {LookAt({3, 0, 0}, {0, 0, 0}), LookAt({3, 0.001, 0}, {0, 0, 0})};
  auto parallel = TriangulatePoint(Views(close, {0, 0, 0}, 0.0, &rng));
  ASSERT_FALSE(parallel.ok());
  EXPECT_NE(parallel.status().message().find("parallel"), std::string::npos);

  // Cameras facing each other through the point see it along one line: no depth on it.
  Scene facing;
  facing.cameras = {Camera(1000), Camera(1000)};
  facing.poses = {LookAt({3, 0, 0}, {0, 0, 0}), LookAt({-3, 0.001, 0}, {0, 0, 0})};
  auto along_one_line = TriangulatePoint(Views(facing, {0, 0, 0}, 0.0, &rng));
  ASSERT_FALSE(along_one_line.ok());
  EXPECT_NE(along_one_line.status().message().find("parallel"), std::string::npos);

  // Opposite cameras with pixels of a point that would be behind one of them: mirror a view.
  Scene opposite;
  opposite.cameras = {Camera(1000), Camera(1000)};
  opposite.poses = {LookAt({3, 0, 0}, {0, 0, 0}), LookAt({0, 3, 0}, {0, 0, 0})};
  auto behind_views = Views(opposite, {0.2, 0.1, 0.05}, 0.0, &rng);
  // A pose turned by 180 degrees about its own y axis looks away from the point.
  const Eigen::Quaterniond flip(Eigen::AngleAxisd(kPi, Eigen::Vector3d::UnitY()));
  behind_views[1].cam_from_world =
      Rigid3d(flip, Eigen::Vector3d::Zero()) * behind_views[1].cam_from_world;
  auto behind = TriangulatePoint(behind_views);
  EXPECT_FALSE(behind.ok());
}

}  // namespace
}  // namespace plumb
