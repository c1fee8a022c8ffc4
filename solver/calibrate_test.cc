// SPDX-License-Identifier: Apache-2.0
// Tests of Calibrate's single-camera path: the Calibration it builds (world = camera frame),
// and the errors that name the camera or the problem.
#include "solver/calibrate.h"

#include <gtest/gtest.h>

#include <cmath>

#include "solver/math/constants.h"
#include "solver/zhang1d/zhang1d_simulation.h"

namespace plumb {
namespace {

Dataset Zhang2004Dataset(const Zhang2004SceneOptions& so, uint64_t seed) {
  const Zhang2004Scene scene = SimulateZhang2004Scene(so, seed);
  Dataset d;
  d.rig.cameras = {{"cam-A", so.width, so.height}};
  d.rig.string.bead_distances_m = so.bead_distances_m;
  for (const StringObservation& o : scene.input.observations) {
    for (size_t k = 0; k < o.beads.size(); ++k) {
      BeadPoint p;
      p.camera = CameraIndex(0);
      p.instant = InstantId(o.instant.value() * 10 + 7);
      p.bead = o.beads[k];
      p.uv = o.uv[k];
      d.points.push_back(p);
    }
  }
  return d;
}

TEST(Calibrate, SingleCameraIsCalibratedInItsOwnFrame) {
  Zhang2004SceneOptions so;
  so.noise_px = 0.5;
  so.bead_distances_m = {0.2, 0.45, 0.7};
  const Dataset d = Zhang2004Dataset(so, 5);
  auto c = Calibrate(d);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_TRUE(c->success);
  ASSERT_EQ(c->cameras.size(), 1u);
  const CameraCalibration& cam = c->cameras[0];
  EXPECT_EQ(cam.camera.id, "cam-A");
  EXPECT_TRUE(cam.calibrated);
  EXPECT_EQ(cam.cam_from_world.RotationMatrix(), Eigen::Matrix3d::Identity());
  EXPECT_EQ(cam.cam_from_world.translation, Eigen::Vector3d::Zero());
  for (int p = 0; p < kNumIntrinsicParams; ++p) {
    EXPECT_GT(cam.intrinsics_stddev[p], 0.0);
    EXPECT_LT(std::abs(cam.intrinsics.IntrinsicParams()[p] - so.camera.IntrinsicParams()[p]),
              4.0 * cam.intrinsics_stddev[p]);
  }
  EXPECT_EQ(cam.distortion_stddev[kK1], 0.0);  // Not estimated: fixed.
  // ML residuals per point (two coordinates): sigma * sqrt(2 (1 - p/m)).
  EXPECT_NEAR(cam.rms_px, 0.4 * std::sqrt(2.0), 0.1 * std::sqrt(2.0));
  EXPECT_EQ(cam.num_instants, so.num_instants);
  EXPECT_EQ(cam.num_observations, 3 * so.num_instants);
  EXPECT_GT(cam.coverage, 0.1);
  ASSERT_EQ(c->fixed_points_world.size(), 1u);
  EXPECT_LT((c->fixed_points_world[0] - so.fixed_point_in_cam).norm(), 0.05);
  EXPECT_NE(c->world_frame.find("cam-A"), std::string::npos);
  EXPECT_TRUE(std::isnan(c->bead_spacing_error_pct));
  EXPECT_TRUE(std::isnan(c->bead_spacing_error_mm));
  EXPECT_EQ(c->num_observations, cam.num_observations);
  EXPECT_GT(c->created_unix_ns, 0);
  EXPECT_FALSE(c->calibration_id.empty());
}

TEST(Calibrate, OptionsReachTheSolver) {
  Zhang2004SceneOptions so;
  so.noise_px = 0.3;
  const Dataset d = Zhang2004Dataset(so, 6);
  CalibrateOptions options;
  options.zhang1d.fix_skew = true;
  ASSERT_TRUE(ParseDistortionModel("k1", &options.zhang1d.estimate_distortion));
  auto c = Calibrate(d, options);
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->cameras[0].intrinsics.skew, 0.0);
  EXPECT_GT(c->cameras[0].distortion_stddev[kK1], 0.0);
  EXPECT_EQ(c->cameras[0].distortion_stddev[kK2], 0.0);
}

TEST(Calibrate, ErrorsNameTheCameraAndTheProblem) {
  Zhang2004SceneOptions so;
  so.num_instants = 5;
  auto c = Calibrate(Zhang2004Dataset(so, 7));
  ASSERT_FALSE(c.ok());
  EXPECT_EQ(c.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(c.status().message().find("camera 'cam-A'"), std::string::npos);
  EXPECT_NE(c.status().message().find("too few instants"), std::string::npos);

  so.num_instants = 20;
  so.phi_min = so.phi_max = 1.25 * kPi;
  c = Calibrate(Zhang2004Dataset(so, 8));
  ASSERT_FALSE(c.ok());
  EXPECT_NE(c.status().message().find("one plane"), std::string::npos) << c.status().message();

  Dataset d = Zhang2004Dataset(Zhang2004SceneOptions{}, 9);
  d.points[4].bead = 9;
  EXPECT_EQ(Calibrate(d).status().code(), StatusCode::kOutOfRange);
  d = Zhang2004Dataset(Zhang2004SceneOptions{}, 9);
  d.points[5].uv.y() = std::nan("");
  EXPECT_FALSE(Calibrate(d).ok());
  d = Zhang2004Dataset(Zhang2004SceneOptions{}, 9);
  d.points.push_back(d.points[3]);
  auto dup = Calibrate(d);
  ASSERT_FALSE(dup.ok());
  EXPECT_NE(dup.status().message().find("duplicate"), std::string::npos);
  d = Zhang2004Dataset(Zhang2004SceneOptions{}, 9);
  d.points.clear();
  EXPECT_FALSE(Calibrate(d).ok());
  d = Zhang2004Dataset(Zhang2004SceneOptions{}, 9);
  d.rig.string.bead_distances_m = {0.0, 0.7, 0.35};
  EXPECT_FALSE(Calibrate(d).ok());
  // A free wand cannot calibrate one camera (chapter 2.5.1): refused, not solved as a swing.
  d = Zhang2004Dataset(Zhang2004SceneOptions{}, 9);
  d.rig.string.motion = StringMotion::kFree;
  auto wand = Calibrate(d);
  ASSERT_FALSE(wand.ok());
  EXPECT_NE(wand.status().message().find("one camera cannot be calibrated from a free-moving wand"),
            std::string::npos)
      << wand.status().message();
}

TEST(Calibrate, CoverageCountsGridCells) {
  EXPECT_EQ(ImageCoverage({}, 640, 480), 0.0);
  EXPECT_EQ(ImageCoverage({{0, 0}}, 640, 480, 2), 0.25);
  EXPECT_EQ(ImageCoverage({{0, 0}, {639, 479}, {1, 1}}, 640, 480, 2), 0.5);
  EXPECT_EQ(ImageCoverage({{-100, 0}}, 640, 480, 2), 0.0);
}

}  // namespace
}  // namespace plumb
