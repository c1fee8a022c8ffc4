// SPDX-License-Identifier: Apache-2.0
// plumbd end to end with a hand-held wand (issue 12), in a private network namespace: the
// synthetic capture backend renders a small wand room (capture/synthetic/rooms: `string.motion:
// free`), the tracker identifies the wand's beads from their spacing, the collector gathers the
// instants, the solver calibrates the room from the wand alone (world frame: camera 0's), and
// the calibration is checked against the ground truth of `plumb simulate` for the same room.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "tests/daemon_room_run.h"
#include "tests/daemon_test_support.h"
#include "tests/truth_check.h"

namespace plumb {
namespace {

using daemon_test::Child;
using std::chrono::seconds;

// 4 cameras of 640x480 on a 2.2 m ring, a 3-bead wand of 0.5 m (unequal gaps: the tracker tells
// its ends apart) waved for 60 s, 60 frames per second.
constexpr const char* kRoom = R"(
seed: 5
cameras:
  count: 4
  image_size: [640, 480]
  focal_length_px: 520
  ring_radius_m: 2.2
  ring_height_m: 1.8
  frame_rate_hz: 60
  exposure_us: 1000
string: {bead_distances_m: [0, 0.2, 0.5], bead_radius_m: 0.015, motion: free}
hangings:
  - {duration_s: 60, volume_center_m: [0, 0, 1.2], volume_half_size_m: [0.5, 0.5, 0.35]}
render: {distractors: {count: 0}}
)";

// Role all, the synthetic backend on the room above in real time (its simulated clock runs each
// camera as fast as it renders: their times drift apart by seconds), 90 instants per camera,
// then solve. Every synthetic camera exposes at the instant, as a triggered room does, but a
// frame is stamped with the wall clock when it is rendered: the solve is synchronized, since the
// continuous-time model would fit that jitter as clock offsets (a free-running wand in that
// model: NetworkWandTime in solver/network/network_wand_test.cc).
std::string Config(const std::string& room) {
  return "name: plumbd-wand\nrole: all\nlog_level: info\n"
         "string: {bead_distances_m: [0, 0.2, 0.5], motion: free}\n"
         "backends:\n  synthetic: {room: " +
         room +
         ", realtime: true}\n"
         "cameras:\n  - {backend: synthetic, device: \"*\"}\n"
         "collection: {instants_per_camera: 90, min_beads: 3, start_on_boot: true}\n"
         "solver: {timing: synchronized}\n"
         "http: {enabled: false}\nreport: {enabled: false}\nwatch: {enabled: false}\n" +
         daemon_test::kClosedNetworkSecurity;
}

// The bounds of tests/truth_check.h with the floors of tests/daemon_room_test.cc for what no
// covariance sees (the perspective offset of a sphere's silhouette): 0.01 % of the focal length,
// 0.1 px of principal point, 0.01 deg and 0.5 mm of relative pose (they were 10-30 times larger
// while the tracker's weights carried the background's slope into the beads). The worst check
// uses ~25 % of its bound.
TEST(DaemonWandTest, CollectsAWandAndCalibratesTheRoom) {
  const std::string why = daemon_test::EnterPrivateNetworkNamespace();
  if (!why.empty()) GTEST_SKIP() << "no private network namespace: " << why;
  for (const std::string& p : {daemon_test::PlumbdPath(), daemon_test::PlumbPath()}) {
    if (::access(p.c_str(), X_OK) != 0) GTEST_SKIP() << p << " is not built";
  }
  const std::string dir = daemon_test::FreshDir("daemon_wand");
  Child plumbd;
  daemon_test::RoomRun run;
  daemon_test::RunRoomUntilCalibrated(dir, kRoom, Config(dir + "/room.yaml"), seconds(60), &plumbd,
                                      &run);
  if (HasFatalFailure()) return;
  EXPECT_EQ(run.message.num_cameras, 4);
  EXPECT_GE(run.message.num_instants, 90);
  const Calibration* c = &run.calibration;
  EXPECT_NE(c->world_frame.find("the frame of camera"), std::string::npos) << c->world_frame;
  truth_check::Floors floors;
  floors.focal_fraction = 1e-4;
  floors.principal_point_px = 0.1;
  floors.rotation_deg = 0.01;
  floors.position_mm = 0.5;
  const truth_check::Worst worst =
      truth_check::ExpectMatchesTruth(*c, run.truth, floors, "plumbd on a wand room");
  RecordProperty("relative_position_error_mm", std::to_string(worst.position_mm));
  plumbd.Signal(SIGTERM);
  EXPECT_NE(plumbd.Wait(seconds(20)), -1);
}

}  // namespace
}  // namespace plumb
