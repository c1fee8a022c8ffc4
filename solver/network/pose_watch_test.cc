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

const Room& TheRoom() {
  static const Room* room = [] {
    auto* r = new Room;
    testing::RoomSpec spec;
    spec.num_cameras = 6;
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
    return r;
  }();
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
PoseWatch Watch(int bumped, int bump_at, double angle_deg, const PoseWatchOptions& options) {
  const Room& room = TheRoom();
  auto watch = PoseWatch::Create(room.calibration, options);
  EXPECT_TRUE(watch.ok()) << watch.status().ToString();
  std::mt19937_64 rng(17);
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
