// SPDX-License-Identifier: Apache-2.0
// The chapter's cross-check (Table 2.2): one camera of the simulated room calibrated by the 1D
// method (the swinging bead string, solver/calibrate.h) and by the plane method (a chessboard
// rendered for the same camera, same pixel noise). The intrinsics agree within their combined
// standard deviations.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>

#include "solver/calibrate.h"
#include "solver/plane/planar_calibration.h"
#include "solver/plane/plane_test_util.h"
#include "solver/simulation/observation_generator.h"
#include "solver/simulation/scene.h"

namespace plumb {
namespace {

constexpr double kSigmaPx = 0.5;

TEST(PlaneVs1d, TheSameCameraGetsTheSameIntrinsicsFromBothMethods) {
  sim::SceneOptions scene_options;
  scene_options.room.num_cameras = 1;
  scene_options.SetNumInstantsPerHanging(400);
  scene_options.seed = 12;
  auto scene = sim::SimulateScene(scene_options);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  sim::ObservationOptions noise;
  noise.noise_sigma_px = kSigmaPx;
  noise.seed = 13;
  auto obs = sim::MakeObservations(*scene, noise);
  ASSERT_TRUE(obs.ok()) << obs.status().ToString();
  const sim::SimCamera& camera = scene->cameras[0];

  CalibrateOptions one_d;
  one_d.zhang1d.fix_skew = true;
  one_d.zhang1d.estimate_distortion = {true, true, false, false, false};
  auto string_calib = Calibrate(obs->dataset, one_d);
  ASSERT_TRUE(string_calib.ok()) << string_calib.status().ToString();
  const CameraCalibration& a = string_calib->cameras[0];

  PlanarInput board;
  board.camera = camera.info;
  board.board_points = plane_test::TestBoard();
  const auto poses = plane_test::TestPoses(12, 14, board.board_points);
  board.views = plane_test::RenderViews(camera.intrinsics, board.board_points, poses, kSigmaPx, 15);
  for (const PlanarView& v : board.views) {
    for (const Eigen::Vector2d& p : v.uv) {
      ASSERT_TRUE(p.x() > 0 && p.y() > 0 && p.x() < camera.info.width &&
                  p.y() < camera.info.height);
    }
  }
  auto plane = CalibratePlanar(board);
  ASSERT_TRUE(plane.ok()) << plane.status().ToString();
  ASSERT_TRUE(plane->summary.success) << plane->summary.message;

  const CameraIntrinsics& t = camera.intrinsics;
  const double truth[4] = {t.fx, t.fy, t.cx, t.cy};
  const double one[4] = {a.intrinsics.fx, a.intrinsics.fy, a.intrinsics.cx, a.intrinsics.cy};
  const double two[4] = {plane->intrinsics.fx, plane->intrinsics.fy, plane->intrinsics.cx,
                         plane->intrinsics.cy};
  const char* names[4] = {"fx", "fy", "cx", "cy"};
  std::printf("        truth      1D (string)          plane (board)        diff / combined sd\n");
  for (int p = 0; p < 4; ++p) {
    const double s1 = a.intrinsics_stddev[p], s2 = plane->covariance.intrinsics_stddev[p];
    const double combined = std::hypot(s1, s2);
    std::printf("  %s %10.3f %10.3f +- %6.3f  %10.3f +- %6.3f  %6.2f\n", names[p], truth[p], one[p],
                s1, two[p], s2, (one[p] - two[p]) / combined);
    ASSERT_GT(s1, 0.0);
    ASSERT_GT(s2, 0.0);
    // Independent estimates of one camera: their difference has sd `combined`.
    EXPECT_LT(std::abs(one[p] - two[p]), 3.0 * combined) << names[p];
    // And each is within its own reported uncertainty of the truth.
    EXPECT_LT(std::abs(one[p] - truth[p]), 4.0 * s1) << names[p] << " (1D)";
    EXPECT_LT(std::abs(two[p] - truth[p]), 4.0 * s2) << names[p] << " (plane)";
  }
}

}  // namespace
}  // namespace plumb
