// SPDX-License-Identifier: Apache-2.0
// Tests of the geometric simulator: projection against OpenCV, the world-frame convention,
// visibility at the image border and behind the camera, bead occlusion, capture timing, several
// hangings, the experiment of Zhang (2004), §2.5.7, and determinism.
#include "solver/simulation/scene.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>

#include "solver/math/constants.h"

namespace plumb::sim {
namespace {

SceneOptions SmallScene(int instants = 60) {
  SceneOptions o;
  o.SetNumInstantsPerHanging(instants);
  return o;
}

std::vector<cv::Point2d> OpenCvProject(const SimCamera& camera,
                                       const std::vector<Eigen::Vector3d>& points) {
  std::vector<cv::Point3d> object;
  object.reserve(points.size());
  for (const Eigen::Vector3d& p : points) object.emplace_back(p.x(), p.y(), p.z());
  cv::Mat rotation;
  cv::eigen2cv(Eigen::Matrix3d(camera.cam_from_world.RotationMatrix()), rotation);
  cv::Mat rvec;
  cv::Rodrigues(rotation, rvec);
  const Eigen::Vector3d& t = camera.cam_from_world.translation;
  const cv::Mat tvec = (cv::Mat_<double>(3, 1) << t.x(), t.y(), t.z());
  const CameraIntrinsics& k = camera.intrinsics;
  const cv::Mat K = (cv::Mat_<double>(3, 3) << k.fx, k.skew, k.cx, 0, k.fy, k.cy, 0, 0, 1);
  const cv::Mat dist =
      (cv::Mat_<double>(1, 5) << k.dist[0], k.dist[1], k.dist[2], k.dist[3], k.dist[4]);
  std::vector<cv::Point2d> image;
  cv::projectPoints(object, rvec, tvec, K, dist, image);
  return image;
}

TEST(SceneTest, ProjectionMatchesOpenCvProjectPoints) {
  StatusOr<SimulatedScene> scene = SimulateScene(SmallScene());
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  int compared = 0;
  for (const SimInstant& instant : scene->instants) {
    for (int c = 0; c < scene->NumCameras(); ++c) {
      const SimCamera& camera = scene->cameras[c];
      ASSERT_TRUE(camera.intrinsics.HasDistortion());
      ASSERT_EQ(camera.intrinsics.skew, 0.0);  // OpenCV's projectPoints has no skew.
      const std::vector<cv::Point2d> expected = OpenCvProject(camera, instant.beads_in_world);
      for (size_t b = 0; b < expected.size(); ++b) {
        const BeadProjection& p = instant.cameras[c].beads[b];
        if (!p.projectable) continue;
        EXPECT_NEAR(p.uv.x(), expected[b].x, 1e-6);
        EXPECT_NEAR(p.uv.y(), expected[b].y, 1e-6);
        ++compared;
      }
    }
  }
  EXPECT_GT(compared, 60 * 8 * 4 * 9 / 10);
}

TEST(SceneTest, WorldFrameConvention) {
  SceneOptions o = SmallScene();
  o.room.start_azimuth_deg = 73.0;  // The room's own axes are arbitrary.
  o.hangings[0].fixed_point_in_room = Eigen::Vector3d(0.3, -0.2, 2.6);
  StatusOr<SimulatedScene> scene = SimulateScene(o);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  EXPECT_EQ(scene->fixed_points_world[0], Eigen::Vector3d::Zero());
  const Eigen::Vector3d c0 = scene->cameras[0].CenterInWorld();
  EXPECT_NEAR(c0.y(), 0.0, 1e-12);
  EXPECT_GT(c0.x(), 1.0);
  // +Z against gravity: the room's +Z, so heights are preserved relative to the fixed point.
  EXPECT_NEAR(c0.z(), o.room.ring_height_m - 2.6, o.room.position_jitter_m + 1e-12);
  for (const SimInstant& instant : scene->instants) {
    const Eigen::Vector3d& u = instant.pose.direction_world;
    EXPECT_NEAR(u.norm(), 1.0, 1e-12);
    EXPECT_LT(u.z(), -std::cos(o.motion.max_swing_angle_deg * kPi / 180.0) + 1e-9);
    // Beads collinear with the fixed point at their exact distances.
    for (int b = 0; b < o.string.NumBeads(); ++b) {
      const Eigen::Vector3d& x = instant.beads_in_world[b];
      EXPECT_NEAR(x.norm(), o.string.bead_distances_m[b], 1e-12);
      EXPECT_NEAR(x.normalized().dot(u), 1.0, 1e-12);
    }
  }
}

TEST(SceneTest, DefaultRoomSeesTheString) {
  StatusOr<SimulatedScene> scene = SimulateScene(SmallScene(100));
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  ASSERT_EQ(scene->NumCameras(), 8);
  for (int c = 0; c < 8; ++c) {
    // Every camera of the default room sees almost every bead at almost every instant.
    EXPECT_GT(scene->summary.visible_beads_per_camera[c], 100 * 4 * 85 / 100) << "camera " << c;
    const SimCamera& cam = scene->cameras[c];
    EXPECT_EQ(cam.info.id, "cam" + std::to_string(c));
    EXPECT_NEAR(cam.intrinsics.fx, 1300.0, 1300.0 * 0.03 + 1e-9);
    EXPECT_NEAR(cam.intrinsics.cx, 639.5, 8.0 + 1e-9);
  }
  // Cameras differ from each other (per-camera variations).
  EXPECT_NE(scene->cameras[0].intrinsics.fx, scene->cameras[1].intrinsics.fx);
  EXPECT_NE(scene->cameras[0].intrinsics.dist[0], scene->cameras[1].intrinsics.dist[0]);
  const Rig rig = scene->MakeRig();
  EXPECT_TRUE(rig.Check().ok());
  EXPECT_EQ(rig.cameras[3].width, 1280);
}

// A camera at the world origin looking along +X, for exact visibility checks.
SimCamera TestCamera() {
  SimCamera c;
  c.info = {"test", 640, 480};
  c.intrinsics.fx = 500.0;
  c.intrinsics.fy = 510.0;
  c.intrinsics.cx = 320.0;
  c.intrinsics.cy = 240.0;
  c.intrinsics.dist = {-0.2, 0.05, 1e-3, -1e-3, 0.0};
  c.cam_from_world = LookAt(Eigen::Vector3d::Zero(), Eigen::Vector3d(1, 0, 0), 0.0);
  c.max_valid_radius = MaxMonotonicRadius(c.intrinsics.dist);
  return c;
}

// The world point at depth 2 m whose image is `pixel`.
Eigen::Vector3d PointAtPixel(const SimCamera& c, const Eigen::Vector2d& pixel) {
  Eigen::Vector2d xy;
  EXPECT_TRUE(c.intrinsics.Unproject(pixel, &xy));
  return c.cam_from_world.Inverse() * (2.0 * Eigen::Vector3d(xy.x(), xy.y(), 1.0));
}

TEST(SceneTest, VisibilityAtTheImageBorder) {
  const SimCamera c = TestCamera();
  struct Case {
    Eigen::Vector2d pixel;
    bool in_image;
  };
  const Case cases[] = {
      {{-0.49, 100.0}, true},   {{-0.51, 100.0}, false},  {{639.49, 100.0}, true},
      {{639.51, 100.0}, false}, {{200.0, -0.49}, true},   {{200.0, -0.51}, false},
      {{200.0, 479.49}, true},  {{200.0, 479.51}, false}, {{0.0, 0.0}, true},
      {{639.0, 479.0}, true},
  };
  for (const Case& k : cases) {
    const PointProjection p = ProjectToCamera(c, PointAtPixel(c, k.pixel));
    EXPECT_TRUE(p.in_front);
    EXPECT_NEAR((p.uv - k.pixel).norm(), 0.0, 1e-6);
    EXPECT_EQ(p.in_image, k.in_image) << k.pixel.transpose();
  }
  // Behind the camera: never in the image, even though x/z would land inside.
  const PointProjection behind = ProjectToCamera(c, Eigen::Vector3d(-2.0, 0.0, 0.0));
  EXPECT_FALSE(behind.in_front);
  EXPECT_FALSE(behind.in_image);
}

TEST(SceneTest, PointsBeyondTheLensModelAreNotProjected) {
  // k1 = -0.5: r (1 + k1 r^2) folds back at r = sqrt(1 / 1.5); a point far off-axis must not be
  // reported at the folded (in-image) pixel.
  SimCamera c = TestCamera();
  c.intrinsics.dist = {-0.5, 0.0, 0.0, 0.0, 0.0};
  c.max_valid_radius = MaxMonotonicRadius(c.intrinsics.dist);
  EXPECT_NEAR(c.max_valid_radius, std::sqrt(1.0 / 1.5), 2e-3);
  const Eigen::Vector3d far_off_axis = c.cam_from_world.Inverse() * Eigen::Vector3d(1.5, 0.0, 1.0);
  Eigen::Vector2d folded;
  ASSERT_TRUE(c.intrinsics.Project(Eigen::Vector3d(1.5, 0.0, 1.0), &folded));
  ASSERT_GT(folded.x(), 0.0);  // The raw polynomial would put it inside the image.
  ASSERT_LT(folded.x(), 640.0);
  const PointProjection p = ProjectToCamera(c, far_off_axis);
  EXPECT_TRUE(p.in_front);
  EXPECT_FALSE(p.projectable);
  EXPECT_FALSE(p.in_image);
}

TEST(SceneTest, NearerBeadHidesTheBeadBehindIt) {
  const SimCamera c = TestCamera();
  BeadString string{{0.25, 0.5, 0.75}, plumb::StringMotion::kFixedPoint, {}};
  StringPose pose;
  pose.fixed_point_world = Eigen::Vector3d(3.0, 0.0, 0.0);
  pose.direction_world = Eigen::Vector3d(-1.0, 0.0, 0.0);  // Pointing straight at the camera.
  std::vector<BeadProjection> beads = ProjectString(c, pose, string, 0.01);
  EXPECT_TRUE(beads[2].visible());  // Nearest.
  EXPECT_TRUE(beads[0].occluded);
  EXPECT_TRUE(beads[1].occluded);
  EXPECT_NEAR(beads[2].radius_px, 505.0 * 0.01 / 2.25, 1e-9);
  pose.direction_world = Eigen::Vector3d(0.0, 0.0, -1.0);  // Hanging: all apart.
  beads = ProjectString(c, pose, string, 0.01);
  for (const BeadProjection& b : beads) EXPECT_TRUE(b.visible());
}

// A rolling shutter: each bead is where the string was when its own row was exposed, that is
// at capture time + line delay x its row (checked against the motion at that time), and the
// camera is marked rolling in the rig; free-running latencies differ per camera.
TEST(SceneTest, RollingShutterBeadsAreAtTheTimeOfTheirRow) {
  SceneOptions o = SmallScene(60);
  o.instant_rate_hz = 30.0;
  o.room.frame_rate_hz = 30.0;  // The readout of 1024 rows (25.6 ms) fits in a frame.
  o.room.line_delay_ns = 25'000.0;
  o.room.timestamp_bias_spread_ns = 8'000'000;
  StatusOr<SimulatedScene> scene = SimulateScene(o);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  const Rig rig = scene->MakeRig();
  double largest_shift_px = 0.0;
  std::vector<int64_t> biases;
  for (int c = 0; c < scene->NumCameras(); ++c) {
    const SimCamera& cam = scene->cameras[c];
    EXPECT_EQ(rig.cameras[c].shutter, Shutter::kRolling);
    EXPECT_FALSE(rig.cameras[c].LineDelayGiven());
    EXPECT_LE(std::abs(cam.timestamp_bias_ns), 8'000'000);
    biases.push_back(cam.timestamp_bias_ns);
    for (const SimInstant& instant : scene->instants) {
      const CameraCapture& cap = instant.cameras[c];
      for (int k = 0; k < o.string.NumBeads(); ++k) {
        const BeadProjection& b = cap.beads[k];
        if (!b.projectable) continue;
        const double t = cap.capture_time_s + 25e-6 * b.uv.y();
        const PointProjection at_row =
            ProjectToCamera(cam, BeadInWorld(scene->motion->PoseAt(t), o.string, k));
        EXPECT_LT((at_row.uv - b.uv).norm(), 1e-6) << "camera " << c << " bead " << k;
        const PointProjection at_capture = ProjectToCamera(cam, BeadInWorld(cap.pose, o.string, k));
        largest_shift_px = std::max(largest_shift_px, (at_capture.uv - b.uv).norm());
      }
    }
  }
  // The readout matters (the test would pass with a global shutter otherwise).
  EXPECT_GT(largest_shift_px, 1.0);
  std::sort(biases.begin(), biases.end());
  EXPECT_NE(biases.front(), biases.back());
}

TEST(SceneTest, CaptureTimingOffsetsJitterAndDrops) {
  SceneOptions o = SmallScene(400);
  o.room.time_offset_spread_ns = 5'000'000;
  o.room.capture_jitter_ns = 100'000;
  o.room.timestamp_bias_ns = 2'000'000;
  o.room.drop_probability = 0.1;
  StatusOr<SimulatedScene> scene = SimulateScene(o);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  int dropped = 0, total = 0;
  for (int c = 0; c < scene->NumCameras(); ++c) {
    const SimCamera& cam = scene->cameras[c];
    EXPECT_LE(std::abs(cam.time_offset_ns), 5'000'000);
    double sum = 0.0, sum_sq = 0.0;
    for (const SimInstant& instant : scene->instants) {
      const CameraCapture& cap = instant.cameras[c];
      const double delay_ns = (cap.capture_time_s - instant.time_s) * 1e9 - cam.time_offset_ns;
      sum += delay_ns;
      sum_sq += delay_ns * delay_ns;
      EXPECT_NEAR(
          static_cast<double>(cap.timestamp_ns - o.start_time_ns) - cap.capture_time_s * 1e9,
          2'000'000.0, 1.0);
      // The string is where the pendulum is at the capture time, not at the nominal time.
      EXPECT_NEAR(
          (cap.pose.direction_world - scene->motion->PoseAt(cap.capture_time_s).direction_world)
              .norm(),
          0.0, 1e-12);
      dropped += cap.dropped ? 1 : 0;
      ++total;
    }
    const double n = static_cast<double>(scene->instants.size());
    const double stddev = std::sqrt(sum_sq / n - (sum / n) * (sum / n));
    // Sample std of 400 Gaussian draws: within 4 standard errors (sigma / sqrt(2n)).
    EXPECT_NEAR(stddev, 100'000.0, 4.0 * 100'000.0 / std::sqrt(2.0 * n));
  }
  // Binomial(total, 0.1) within 4 sigma.
  const double expected = 0.1 * total;
  EXPECT_NEAR(dropped, expected, 4.0 * std::sqrt(total * 0.1 * 0.9));
}

TEST(SceneTest, SeveralHangings) {
  SceneOptions o = SmallScene();
  o.hangings = {HangingOptions{Eigen::Vector3d(0, 0, 2.5), 5.0},
                HangingOptions{Eigen::Vector3d(0.4, 0.3, 2.5), 3.0},
                HangingOptions{Eigen::Vector3d(-0.3, 0.2, 2.4), 4.0}};
  StatusOr<SimulatedScene> scene = SimulateScene(o);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  ASSERT_EQ(scene->fixed_points_world.size(), 3u);
  EXPECT_EQ(scene->instants.size(), 120u);
  // The fixed points keep their distances from the room description.
  EXPECT_NEAR((scene->fixed_points_world[1] - scene->fixed_points_world[0]).norm(), 0.5, 1e-12);
  EXPECT_NEAR(scene->fixed_points_world[2].z(), -0.1, 1e-12);
  int counts[3] = {0, 0, 0};
  for (const SimInstant& instant : scene->instants) {
    const int h = instant.hanging.value();
    ++counts[h];
    EXPECT_EQ(instant.pose.fixed_point_world, scene->fixed_points_world[h]);
    EXPECT_NEAR((instant.beads_in_world[0] - scene->fixed_points_world[h]).norm(), 0.25, 1e-12);
  }
  EXPECT_EQ(counts[0], 50);
  EXPECT_EQ(counts[1], 30);
  EXPECT_EQ(counts[2], 40);
  // Each hanging has its own pendulum (released differently).
  EXPECT_NE(scene->motion->Pendulum(0)->StateAt(0.0).direction,
            scene->motion->Pendulum(1)->StateAt(0.0).direction);
}

TEST(SceneTest, PlanarModeKeepsEveryInstantInOnePlane) {
  SceneOptions o = SmallScene(200);
  o.motion.mode = MotionMode::kPlanar;
  o.motion.plane_azimuth_deg = 30.0;
  StatusOr<SimulatedScene> scene = SimulateScene(o);
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  const Eigen::Vector3d normal(-std::sin(kPi / 6), std::cos(kPi / 6), 0.0);
  double spread = 0.0;
  for (const SimInstant& instant : scene->instants) {
    EXPECT_NEAR(instant.pose.direction_world.dot(normal), 0.0, 1e-12);
    spread = std::max(spread, std::abs(instant.pose.direction_world.x()));
  }
  EXPECT_GT(spread, 0.2);  // It does swing.
}

TEST(SceneTest, Zhang2004ExperimentGeometry) {
  StatusOr<SimulatedScene> scene = SimulateScene(Zhang2004ExperimentOptions(100, 7));
  ASSERT_TRUE(scene.ok()) << scene.status().ToString();
  ASSERT_EQ(scene->NumCameras(), 1);
  ASSERT_EQ(scene->instants.size(), 100u);
  const SimCamera& cam = scene->cameras[0];
  EXPECT_EQ(cam.intrinsics.K(),
            (Eigen::Matrix3d() << 1000, 0, 320, 0, 1000, 240, 0, 0, 1).finished());
  EXPECT_FALSE(cam.intrinsics.HasDistortion());
  EXPECT_EQ(cam.info.width, 640);
  // The fixed point A at [0, 35, 150] cm in the camera frame.
  EXPECT_NEAR(
      (cam.cam_from_world * scene->fixed_points_world[0] - Eigen::Vector3d(0, 0.35, 1.5)).norm(),
      0.0, 1e-12);
  const Eigen::Matrix3d r = cam.cam_from_world.RotationMatrix();
  for (const SimInstant& instant : scene->instants) {
    const Eigen::Vector3d d = r * instant.pose.direction_world;
    const double theta = std::acos(d.z());
    double phi = std::atan2(d.y(), d.x());
    if (phi < 0.0) phi += 2.0 * kPi;
    EXPECT_GE(theta, kPi / 6 - 1e-9);
    EXPECT_LE(theta, 5 * kPi / 6 + 1e-9);
    EXPECT_GE(phi, kPi - 1e-9);
    EXPECT_LE(phi, 2 * kPi + 1e-9);
    // B = A + 0.7 d, projected through the pinhole.
    const Eigen::Vector3d b = Eigen::Vector3d(0, 0.35, 1.5) + 0.7 * d;
    const Eigen::Vector2d expected(1000 * b.x() / b.z() + 320, 1000 * b.y() / b.z() + 240);
    EXPECT_NEAR((instant.cameras[0].beads[2].uv - expected).norm(), 0.0, 1e-9);
  }
  // The directions are spread, not repeated.
  EXPECT_GT(
      (scene->instants[0].pose.direction_world - scene->instants[1].pose.direction_world).norm(),
      1e-3);
}

TEST(SceneTest, DeterministicFromTheSeed) {
  SceneOptions o = SmallScene(50);
  o.seed = 9;
  StatusOr<SimulatedScene> a = SimulateScene(o);
  StatusOr<SimulatedScene> b = SimulateScene(o);
  o.seed = 10;
  StatusOr<SimulatedScene> c = SimulateScene(o);
  ASSERT_TRUE(a.ok() && b.ok() && c.ok());
  EXPECT_EQ(a->cameras[2].intrinsics.fx, b->cameras[2].intrinsics.fx);
  EXPECT_EQ(a->instants[49].pose.direction_world, b->instants[49].pose.direction_world);
  EXPECT_NE(a->cameras[2].intrinsics.fx, c->cameras[2].intrinsics.fx);
  EXPECT_NE(a->instants[49].pose.direction_world, c->instants[49].pose.direction_world);
}

TEST(SceneTest, OverridesReplaceOneCameraOnly) {
  SceneOptions o = SmallScene(5);
  StatusOr<SimulatedScene> base = BuildScene(o);
  CameraOverride ov;
  ov.index = 3;
  ov.id = "side";
  ov.width = 640;
  ov.height = 480;
  ov.fx = 700.0;
  o.room.overrides = {ov};
  StatusOr<SimulatedScene> changed = BuildScene(o);
  ASSERT_TRUE(base.ok() && changed.ok());
  EXPECT_EQ(changed->cameras[3].info.id, "side");
  EXPECT_EQ(changed->cameras[3].info.width, 640);
  EXPECT_EQ(changed->cameras[3].intrinsics.fx, 700.0);
  EXPECT_NEAR(changed->cameras[3].intrinsics.cx, 319.5, 8.0 + 1e-9);
  EXPECT_EQ(changed->cameras[2].intrinsics.fx, base->cameras[2].intrinsics.fx);
  EXPECT_EQ(changed->cameras[4].cam_from_world.translation,
            base->cameras[4].cam_from_world.translation);
}

TEST(SceneTest, CheckNamesTheBadOption) {
  SceneOptions o;
  o.string.bead_distances_m = {0.5, 0.25};
  EXPECT_NE(SimulateScene(o).status().message().find("string"), std::string::npos);
  o = SceneOptions();
  o.room.num_cameras = 0;
  EXPECT_NE(SimulateScene(o).status().message().find("num_cameras"), std::string::npos);
  o = SceneOptions();
  o.hangings.clear();
  EXPECT_NE(SimulateScene(o).status().message().find("hanging"), std::string::npos);
  o = SceneOptions();
  o.instant_rate_hz = -1;
  EXPECT_NE(SimulateScene(o).status().message().find("instant_rate_hz"), std::string::npos);
  o = SceneOptions();
  o.room.overrides.push_back(CameraOverride{});
  o.room.overrides.back().index = 12;
  EXPECT_NE(SimulateScene(o).status().message().find("overrides[0].index"), std::string::npos);
  o = SceneOptions();
  o.room.exposure_us = 1e6;
  EXPECT_NE(SimulateScene(o).status().message().find("exposure_us"), std::string::npos);
  EXPECT_EQ(ParseMotionMode("planar").value(), MotionMode::kPlanar);
  EXPECT_FALSE(ParseMotionMode("wobbly").ok());
}

}  // namespace
}  // namespace plumb::sim
