// SPDX-License-Identifier: Apache-2.0
// Tests of the bumped-camera watch: a simulated room calibrated on its first instants, then
// watched on the later ones while one camera is turned by 0.2 degrees: that camera is flagged
// soon after, no other camera is, an undisturbed room raises no alarm, and the repaired pose
// agrees with the truth within the uncertainty it reports.
#include "solver/network/pose_watch.h"

#include <gtest/gtest.h>

#include <map>
#include <random>

#include "solver/calibrate.h"
#include "solver/math/statistics.h"
#include "solver/network/network_test_util.h"

namespace plumb {
namespace {

constexpr int kCalibrationInstants = 300;
constexpr int kWatchInstants = 600;
constexpr double kNoisePx = 0.3;

struct Room {
  testing::SimulatedRoom sim;
  Calibration calibration;
  std::map<int64_t, std::vector<BeadPoint>> watch_points;  // Instant id -> its beads.
};

// A room of `num_cameras` calibrated on its first instants (one per size, built once).
const Room& TheRoom(int num_cameras = 6) {
  static std::map<int, const Room*> rooms;
  const Room*& room = rooms[num_cameras];
  if (room != nullptr) return *room;
  auto* r = new Room;
  testing::RoomSpec spec;
  spec.num_cameras = num_cameras;
  spec.num_instants = kCalibrationInstants + kWatchInstants;
  spec.noise_px = kNoisePx;
  spec.seed = 5;
  auto sim = testing::SimulateRoom(spec);
  EXPECT_TRUE(sim.ok()) << sim.status().ToString();
  r->sim = std::move(*sim);
  Dataset calibration_data;
  calibration_data.rig = r->sim.observations.dataset.rig;
  for (const BeadPoint& p : r->sim.observations.dataset.points) {
    if (p.instant.value() < kCalibrationInstants) {
      calibration_data.points.push_back(p);
    } else {
      r->watch_points[p.instant.value()].push_back(p);
    }
  }
  CalibrateOptions options;
  options.network.bundle.num_threads = 2;
  auto calibration = Calibrate(calibration_data, options);
  EXPECT_TRUE(calibration.ok()) << calibration.status().ToString();
  r->calibration = std::move(*calibration);
  room = r;
  return *room;
}

// The camera turned by `angle_deg` about its own vertical image axis (a pan), centre kept.
sim::SimCamera Bumped(const sim::SimCamera& camera, double angle_deg) {
  sim::SimCamera out = camera;
  const Eigen::Quaterniond bump(Eigen::AngleAxisd(angle_deg * kDegToRad, Eigen::Vector3d::UnitY()));
  out.cam_from_world = Rigid3d(bump, Eigen::Vector3d::Zero()) * camera.cam_from_world;
  return out;
}

// The instant's beads as `camera` (index `c`) sees them: exact projection plus noise.
std::vector<BeadPoint> Reobserve(const sim::SimInstant& instant, int c,
                                 const sim::SimCamera& camera, std::mt19937_64* rng) {
  std::normal_distribution<double> noise(0.0, kNoisePx);
  std::vector<BeadPoint> out;
  for (size_t b = 0; b < instant.beads_in_world.size(); ++b) {
    Eigen::Vector2d uv;
    if (!camera.intrinsics.Project(camera.cam_from_world * instant.beads_in_world[b], &uv)) {
      continue;
    }
    if (uv.x() < 0 || uv.y() < 0 || uv.x() > camera.info.width - 1 ||
        uv.y() > camera.info.height - 1) {
      continue;
    }
    BeadPoint p;
    p.camera = CameraIndex(c);
    p.instant = instant.id;
    p.bead = static_cast<int>(b);
    p.uv = uv + Eigen::Vector2d(noise(*rng), noise(*rng));
    out.push_back(p);
  }
  return out;
}

// Feeds the watch instants; from `bump_at` on camera `bumped` is turned by `angle_deg`.
PoseWatch Watch(int bumped, int bump_at, double angle_deg, const PoseWatchOptions& options,
                const Room& room = TheRoom(), uint64_t noise_seed = 17) {
  auto watch = PoseWatch::Create(room.calibration, options);
  EXPECT_TRUE(watch.ok()) << watch.status().ToString();
  std::mt19937_64 rng(noise_seed);
  const sim::SimCamera turned =
      bumped >= 0 ? Bumped(room.sim.scene.cameras[bumped], angle_deg) : sim::SimCamera{};
  for (const sim::SimInstant& instant : room.sim.scene.instants) {
    const int64_t id = instant.id.value();
    if (id < kCalibrationInstants) continue;
    std::vector<BeadPoint> points;
    auto it = room.watch_points.find(id);
    if (it != room.watch_points.end()) points = it->second;
    if (bumped >= 0 && id >= bump_at) {
      points.erase(std::remove_if(points.begin(), points.end(),
                                  [&](const BeadPoint& p) { return p.camera.value() == bumped; }),
                   points.end());
      for (const BeadPoint& p : Reobserve(instant, bumped, turned, &rng)) points.push_back(p);
    }
    EXPECT_TRUE(watch->AddInstant(points).ok());
  }
  return std::move(*watch);
}

TEST(PoseWatch, UndisturbedRoomRaisesNoAlarm) {
  const PoseWatch watch = Watch(-1, 0, 0.0, PoseWatchOptions{});
  for (size_t c = 0; c < watch.cameras().size(); ++c) {
    const CameraWatch& w = watch.cameras()[c];
    EXPECT_FALSE(w.flagged) << "camera " << c << ": " << w.reason;
    EXPECT_GT(w.num_beads, PoseWatchOptions{}.min_beads) << "camera " << c << " was not tested";
    EXPECT_LT(w.statistic, w.threshold) << "camera " << c;
  }
}

TEST(PoseWatch, CameraTurnedByAFifthOfADegreeIsFlaggedAndRepaired) {
  constexpr int kBumped = 2;
  constexpr int kBumpAt = kCalibrationInstants + 200;
  const PoseWatch watch = Watch(kBumped, kBumpAt, 0.2, PoseWatchOptions{});
  ASSERT_EQ(watch.FlaggedCameras(), std::vector<int>{kBumped}) << watch.cameras()[kBumped].reason;
  const CameraWatch& w = watch.cameras()[kBumped];
  EXPECT_GE(w.flagged_at.value(), kBumpAt);
  EXPECT_LT(w.flagged_at.value(), kBumpAt + 200);  // The bound: within 200 instants.
  EXPECT_FALSE(w.reason.empty());

  auto repair = watch.RepairPose(kBumped);
  ASSERT_TRUE(repair.ok()) << repair.status().ToString();
  const Room& room = TheRoom();
  const Rigid3d truth = Bumped(room.sim.scene.cameras[kBumped], 0.2).cam_from_world;
  // Rotation error on the left (as the covariance), against the repair's uncertainty plus the
  // published calibration's for this camera (the anchors carry the world frame's error).
  const Eigen::AngleAxisd e(repair->cam_from_world.rotation * truth.rotation.conjugate());
  const Eigen::Vector3d error = e.angle() * e.axis();
  const Eigen::Matrix3d cov =
      repair->pose_covariance.topLeftCorner<3, 3>() +
      room.calibration.cameras[kBumped].pose_covariance.topLeftCorner<3, 3>();
  const double z2 = error.dot(cov.inverse() * error);
  EXPECT_LT(z2, ChiSquareQuantile(3.0, 0.999))
      << "rotation error " << error.norm() / kDegToRad << " deg";
  std::printf("flagged at instant %lld (bumped at %d); %s; rotation error %.4f deg, z2 %.2f\n",
              static_cast<long long>(w.flagged_at.value()), kBumpAt, repair->message.c_str(),
              error.norm() / kDegToRad, z2);
  EXPECT_NEAR(repair->rotation_change_deg, 0.2, 0.02);
  EXPECT_LT(repair->center_change_m, 0.01);
  EXPECT_LT(repair->rms_px, 2.0 * kNoisePx);
}

// Four cameras: most beads are seen by three of them, and a bead seen by the moved camera and
// two others is triangulated for each partner's test from the moved camera and the third, so a
// partner's median residual can be as large as the moved camera's own. The watch isolates the
// camera whose removal as an anchor makes the others agree: each camera in turn is turned,
// under several noise draws, and only that camera is flagged.
TEST(PoseWatch, InAFourCameraRoomTheMovedCameraIsFlaggedAndNotItsPartners) {
  const Room& room = TheRoom(4);
  constexpr int kBumpAt = kCalibrationInstants + 100;
  int runs = 0, isolated = 0;
  for (int bumped = 0; bumped < 4; ++bumped) {
    for (uint64_t noise_seed = 1; noise_seed <= 5; ++noise_seed) {
      const PoseWatch watch = Watch(bumped, kBumpAt, 0.2, PoseWatchOptions{}, room, noise_seed);
      ++runs;
      const std::vector<int> flagged = watch.FlaggedCameras();
      EXPECT_EQ(flagged, std::vector<int>{bumped})
          << "camera " << bumped << " turned, noise seed " << noise_seed << ": "
          << (flagged.empty() ? std::string("none flagged")
                              : watch.cameras()[flagged.front()].reason);
      if (flagged == std::vector<int>{bumped}) {
        const CameraWatch& w = watch.cameras()[bumped];
        EXPECT_LT(w.flagged_at.value(), kBumpAt + 200);
        if (w.reason.find("failed worse") != std::string::npos) ++isolated;
      }
    }
  }
  std::printf("%d runs; in %d the worst camera at confirmation was a partner of the moved one\n",
              runs, isolated);
}

// The looking-at pose of a camera at `center` aimed at the origin, y down as in the images.
Rigid3d LookingAtTheOrigin(const Eigen::Vector3d& center) {
  const Eigen::Vector3d z = -center.normalized();
  const Eigen::Vector3d x = Eigen::Vector3d::UnitY().cross(z).normalized();
  Eigen::Matrix3d world_from_cam;
  world_from_cam << x, z.cross(x), z;
  const Eigen::Quaterniond q(world_from_cam.transpose());
  return Rigid3d(q, -(q * center));
}

// A partner that fails worse than the moved camera. Camera 1 and camera 2 look at the volume
// from nearly the same side (4 degrees apart), camera 0 from the side, camera 3 from behind on
// the other side but only at bead 0; beads 1-3 are seen by cameras 0-2. Turned by 0.2 degrees,
// camera 1 moves the beads it triangulates with camera 2 far along their depth, so camera 0's
// residuals are many times camera 1's own: camera 0 is the worst camera. Without camera 1 as an
// anchor, bead 0 (cameras 2 and 3) puts camera 0 back in agreement while camera 1 still fails, so
// the watch flags camera 1, and camera 0 never.
TEST(PoseWatch, APartnerFailingWorseThanTheMovedCameraIsNotFlagged) {
  constexpr double kDeg = kDegToRad;
  const std::vector<Eigen::Vector3d> centers = {
      {3, 0, 0},
      {0, 0, -3},
      {3 * std::sin(4 * kDeg), 0, -3 * std::cos(4 * kDeg)},
      {-3 * std::cos(45 * kDeg), 0, 3 * std::sin(45 * kDeg)}};
  Calibration calibration;
  for (size_t c = 0; c < centers.size(); ++c) {
    CameraCalibration cam;
    cam.camera.id = "cam" + std::to_string(c);
    cam.camera.width = 640;
    cam.camera.height = 480;
    cam.intrinsics.fx = cam.intrinsics.fy = 800;
    cam.intrinsics.cx = 320;
    cam.intrinsics.cy = 240;
    cam.cam_from_world = LookingAtTheOrigin(centers[c]);
    cam.calibrated = true;
    calibration.cameras.push_back(cam);
  }
  const Eigen::Quaterniond turn(Eigen::AngleAxisd(0.2 * kDeg, Eigen::Vector3d::UnitY()));
  const Rigid3d moved =
      Rigid3d(turn, Eigen::Vector3d::Zero()) * calibration.cameras[1].cam_from_world;
  constexpr int kInstants = 400, kBumpAt = 100;
  for (const bool bump : {false, true}) {
    auto watch = PoseWatch::Create(calibration, PoseWatchOptions{});
    ASSERT_TRUE(watch.ok()) << watch.status().ToString();
    std::mt19937_64 rng(3);
    std::uniform_real_distribution<double> where(-0.3, 0.3);
    std::normal_distribution<double> noise(0.0, kNoisePx);
    int worst_was_camera0 = 0;
    for (int i = 0; i < kInstants; ++i) {
      std::vector<BeadPoint> points;
      for (int b = 0; b < 4; ++b) {
        const Eigen::Vector3d x(where(rng), where(rng), where(rng));
        for (int c = 0; c < 4; ++c) {
          if (c == 3 && b != 0) continue;
          const Rigid3d pose = bump && c == 1 && i >= kBumpAt
                                   ? moved
                                   : calibration.cameras[static_cast<size_t>(c)].cam_from_world;
          BeadPoint p;
          p.camera = CameraIndex(c);
          p.instant = InstantId(i);
          p.bead = b;
          ASSERT_TRUE(
              calibration.cameras[static_cast<size_t>(c)].intrinsics.Project(pose * x, &p.uv));
          p.uv += Eigen::Vector2d(noise(rng), noise(rng));
          points.push_back(p);
        }
      }
      ASSERT_TRUE(watch->AddInstant(points).ok());
      const std::vector<CameraWatch>& w = watch->cameras();
      if (!w[1].flagged && w[0].statistic > w[0].threshold && w[0].statistic > w[1].statistic) {
        ++worst_was_camera0;
      }
    }
    if (!bump) {
      EXPECT_TRUE(watch->FlaggedCameras().empty()) << watch->cameras()[0].reason;
      continue;
    }
    // The situation the test is about: camera 0 failed worse than camera 1 until camera 1 was
    // flagged.
    EXPECT_GE(worst_was_camera0, PoseWatchOptions{}.confirm_instants);
    ASSERT_EQ(watch->FlaggedCameras(), std::vector<int>{1}) << watch->cameras()[0].reason;
    const CameraWatch& w = watch->cameras()[1];
    EXPECT_LT(w.flagged_at.value(), kBumpAt + 200);
    EXPECT_NE(w.reason.find("camera 'cam0' failed worse"), std::string::npos) << w.reason;
    auto repair = watch->RepairPose(1);
    ASSERT_TRUE(repair.ok()) << repair.status().ToString();
    EXPECT_NEAR(repair->rotation_change_deg, 0.2, 0.02) << repair->message;
  }
}

TEST(PoseWatch, BadInputIsRefusedWithTheReason) {
  const Room& room = TheRoom();
  auto watch = PoseWatch::Create(room.calibration, PoseWatchOptions{});
  ASSERT_TRUE(watch.ok());
  BeadPoint p;
  p.camera = CameraIndex(99);
  Status s = watch->AddInstant({p});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("99"), std::string::npos) << s.message();
  p.camera = CameraIndex(1);
  p.uv = Eigen::Vector2d(std::nan(""), 3.0);
  s = watch->AddInstant({p});
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("non-finite"), std::string::npos) << s.message();
  EXPECT_EQ(watch->RepairPose(1).status().code(), StatusCode::kFailedPrecondition);

  Calibration two = room.calibration;
  two.cameras.resize(2);
  EXPECT_EQ(PoseWatch::Create(two, PoseWatchOptions{}).status().code(),
            StatusCode::kFailedPrecondition);
  PoseWatchOptions bad;
  bad.window_instants = 0;
  EXPECT_EQ(PoseWatch::Create(room.calibration, bad).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace plumb
