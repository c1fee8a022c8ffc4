// SPDX-License-Identifier: Apache-2.0
// Tests of the 3D-target calibration (2.3): noiseless recovery with distortion to 1e-9, several
// cameras and target placements in one world frame, the reported covariance against the
// Monte-Carlo spread, and the refusals (coplanar target, a camera not linked to the world).
#include "solver/object3d/object3d_calibration.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

namespace plumb {
namespace {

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

CameraIntrinsics Camera(double f) {
  CameraIntrinsics k;
  k.fx = f;
  k.fy = 1.01 * f;
  k.cx = 322.0;
  k.cy = 238.0;
  k.dist = {-0.15, 0.04, 0.0, 0.0, 0.0};
  return k;
}

// A camera looking at the target's corner from direction `azimuth`, 0.6 m away (the target fills
// most of the image: from farther, one view of it determines a camera with distortion weakly).
Rigid3d LookingAtTarget(double azimuth) {
  const Eigen::Vector3d centre(0.12, 0.12, 0.12);
  const Eigen::Vector3d eye =
      centre + 0.6 * Eigen::Vector3d(std::cos(azimuth), std::sin(azimuth), 0.35).normalized();
  const Eigen::Vector3d z = (centre - eye).normalized();
  const Eigen::Vector3d x = z.cross(Eigen::Vector3d::UnitZ()).normalized();
  const Eigen::Vector3d y = z.cross(x);
  Eigen::Matrix3d r;
  r << x.transpose(), y.transpose(), z.transpose();
  return Rigid3d(Eigen::Quaterniond(r), -(r * eye));
}

struct Truth {
  std::vector<CameraIntrinsics> cameras;
  std::vector<Rigid3d> cam_from_world;
  std::vector<Rigid3d> world_from_target;  // Per view.
};

// Camera c sees view v when `sees(c, v)`.
Object3dInput Render(const Truth& truth, double sigma, uint64_t seed,
                     const std::function<bool(int, int)>& sees) {
  Object3dInput in;
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma > 0 ? sigma : 1.0);
  in.points = TwoPlaneTarget();
  for (size_t i = 0; i < in.points.size(); ++i) in.point_names.push_back("p" + std::to_string(i));
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    in.cameras.push_back(CameraInfo{"cam" + std::to_string(c), 640, 480});
  }
  for (size_t v = 0; v < truth.world_from_target.size(); ++v) {
    in.views.push_back(static_cast<int64_t>(10 + v));
  }
  for (size_t c = 0; c < truth.cameras.size(); ++c) {
    for (size_t v = 0; v < truth.world_from_target.size(); ++v) {
      if (!sees(static_cast<int>(c), static_cast<int>(v))) continue;
      for (size_t k = 0; k < in.points.size(); ++k) {
        Eigen::Vector2d px;
        const Eigen::Vector3d x =
            truth.cam_from_world[c] * (truth.world_from_target[v] * in.points[k]);
        if (!truth.cameras[c].Project(x, &px)) continue;
        if (sigma > 0) px += Eigen::Vector2d(noise(rng), noise(rng));
        in.observations.push_back(
            {static_cast<int>(c), static_cast<int>(v), static_cast<int>(k), px, 0});
      }
    }
  }
  return in;
}

Truth OneCamera() {
  Truth t;
  t.cameras = {Camera(900.0)};
  t.cam_from_world = {LookingAtTarget(0.8)};
  t.world_from_target = {Rigid3d()};
  return t;
}

TEST(Object3dCalibration, NoiselessTargetIsRecoveredExactlyWithDistortion) {
  const Truth truth = OneCamera();
  const Object3dInput in = Render(truth, 0.0, 1, [](int, int) { return true; });
  auto r = CalibrateObject3d(in);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->summary.success) << r->summary.message;
  const CameraIntrinsics& k = r->cameras[0].intrinsics;
  const CameraIntrinsics& t = truth.cameras[0];
  EXPECT_NEAR(k.fx, t.fx, 1e-9 * t.fx);
  EXPECT_NEAR(k.fy, t.fy, 1e-9 * t.fy);
  EXPECT_NEAR(k.cx, t.cx, 1e-9 * t.fx);
  EXPECT_NEAR(k.cy, t.cy, 1e-9 * t.fx);
  EXPECT_NEAR(k.dist[kK1], t.dist[kK1], 1e-9);
  EXPECT_NEAR(k.dist[kK2], t.dist[kK2], 1e-9);
  EXPECT_LT(r->cameras[0].cam_from_world.rotation.angularDistance(truth.cam_from_world[0].rotation),
            1e-10);
  EXPECT_LT((r->cameras[0].cam_from_world.translation - truth.cam_from_world[0].translation).norm(),
            1e-10);
  EXPECT_LT(r->rms_px, 1e-8);
}

TEST(Object3dCalibration, CamerasAndPlacementsShareOneWorldFrame) {
  Truth truth;
  truth.cameras = {Camera(900.0), Camera(1100.0), Camera(800.0)};
  truth.cam_from_world = {LookingAtTarget(0.6), LookingAtTarget(1.0), LookingAtTarget(0.8)};
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(0.15, Eigen::Vector3d::UnitZ()));
  truth.world_from_target = {Rigid3d(), Rigid3d(turn, Eigen::Vector3d(0.03, -0.02, 0.01))};
  // cam0 sees view 10, cam1 both, cam2 only view 11: cam2 is linked through cam1.
  const Object3dInput in = Render(truth, 0.0, 2, [](int c, int v) {
    return (c == 0 && v == 0) || c == 1 || (c == 2 && v == 1);
  });
  auto r = CalibrateObject3d(in);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_TRUE(r->summary.success) << r->summary.message;
  for (int c = 0; c < 3; ++c) {
    EXPECT_NEAR(r->cameras[c].intrinsics.fx, truth.cameras[c].fx, 1e-8 * truth.cameras[c].fx);
    EXPECT_LT(
        (r->cameras[c].cam_from_world.translation - truth.cam_from_world[c].translation).norm(),
        1e-9);
  }
  EXPECT_LT((r->world_from_target[1].translation - truth.world_from_target[1].translation).norm(),
            1e-9);
  const Calibration calib = MakeObject3dCalibration(in, *r);
  EXPECT_NE(calib.world_frame.find("view 10"), std::string::npos);
  EXPECT_GT(calib.cameras[2].pose_covariance(0, 0), 0.0);
}

TEST(Object3dCalibration, ReportedStandardDeviationsMatchTheMonteCarloSpread) {
  const Truth truth = OneCamera();
  constexpr int kTrials = 60;
  constexpr double kSigma = 0.5;
  std::array<double, 4> sum{}, sum2{}, reported{};
  for (int t = 0; t < kTrials; ++t) {
    auto r = CalibrateObject3d(Render(truth, kSigma, 100 + t, [](int, int) { return true; }));
    ASSERT_TRUE(r.ok()) << r.status().ToString();
    ASSERT_TRUE(r->summary.success) << r->summary.message;
    const auto& c = r->cameras[0];
    const double est[4] = {c.intrinsics.fx, c.intrinsics.fy, c.intrinsics.cx,
                           c.intrinsics.dist[kK1]};
    const double sd[4] = {c.covariance.intrinsics_stddev[kFx], c.covariance.intrinsics_stddev[kFy],
                          c.covariance.intrinsics_stddev[kCx], c.covariance.distortion_stddev[kK1]};
    for (int p = 0; p < 4; ++p) {
      sum[p] += est[p];
      sum2[p] += est[p] * est[p];
      reported[p] += sd[p] / kTrials;
    }
  }
  for (int p = 0; p < 4; ++p) {
    const double mean = sum[p] / kTrials;
    const double empirical = std::sqrt((sum2[p] - kTrials * mean * mean) / (kTrials - 1));
    EXPECT_NEAR(reported[p] / empirical, 1.0, 3.5 / std::sqrt(2.0 * (kTrials - 1))) << p;
  }
}

TEST(Object3dCalibration, CoplanarTargetAndUnlinkedCamerasAreRefused) {
  Truth truth = OneCamera();
  Object3dInput in = Render(truth, 0.1, 3, [](int, int) { return true; });
  for (auto& p : in.points) p.y() = 0.0;  // Flatten onto one plane (pixels no longer match).
  auto flat = CalibrateObject3d(in);
  ASSERT_FALSE(flat.ok());
  EXPECT_NE(flat.status().message().find("coplanar"), std::string::npos) << flat.status().message();
  EXPECT_NE(flat.status().message().find("camera 'cam0', view 10"), std::string::npos);

  Truth two;
  two.cameras = {Camera(900.0), Camera(1000.0)};
  two.cam_from_world = {LookingAtTarget(0.6), LookingAtTarget(1.0)};
  two.world_from_target = {Rigid3d(),
                           Rigid3d(Eigen::Quaterniond::Identity(), Eigen::Vector3d(0.05, 0, 0))};
  auto unlinked = CalibrateObject3d(Render(two, 0.1, 4, [](int c, int v) { return c == v; }));
  ASSERT_FALSE(unlinked.ok());
  EXPECT_NE(unlinked.status().message().find("camera 'cam1' shares no view"), std::string::npos)
      << unlinked.status().message();
}

}  // namespace
}  // namespace plumb
