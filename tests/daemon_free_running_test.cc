// SPDX-License-Identifier: Apache-2.0
// plumbd end to end with free-running cameras (issue 11, part 2, live), in a private network
// namespace: the synthetic backend renders a room whose 4 cameras each expose at their own
// random phase, stamp their frames with their own latency (within +-8 ms) and count them from
// their own start. The collector, the solver's regrouping by time and the continuous-time bundle
// must turn that into the room's calibration and the cameras' clock offsets, checked against the
// ground truth of `plumb simulate` for the same room.
#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <nlohmann/json.hpp>

#include "tests/daemon_room_run.h"
#include "tests/daemon_test_support.h"
#include "tests/truth_check.h"

namespace plumb {
namespace {

using daemon_test::Child;
using std::chrono::seconds;

// 4 cameras of 640x480 at 30 fps on a 2.2 m ring around a 4-bead string swinging for 60 s.
constexpr const char* kRoom = R"(
seed: 3
cameras:
  count: 4
  image_size: [640, 480]
  focal_length_px: 560
  ring_radius_m: 2.2
  frame_rate_hz: 30
  exposure_us: 2000
  timing: {phase: random, latency_spread_ms: 8, own_counters: true}
string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0]}
hangings:
  - {fixed_point_m: [0, 0, 2.5], duration_s: 60}
render: {distractors: {count: 0}}
)";

// Role all on the room above in real time (each camera's frames paced by the wall clock at its
// own phase, stamped with its own latency, as a free-running camera's driver does), 150 instants
// per camera, the solver's default timing (auto: continuous, the cameras run free). (Not the
// simulated clock: there each camera renders as fast as it can, so their clocks drift apart by
// seconds and the collector keeps them out of instants.)
std::string Config(const std::string& room) {
  return "name: plumbd-free\nrole: all\nlog_level: info\n"
         "string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0]}\n"
         "backends:\n  synthetic: {room: " +
         room +
         ", realtime: true}\n"
         "cameras:\n  - {backend: synthetic, device: \"*\"}\n"
         "collection: {instants_per_camera: 150, start_on_boot: true}\n"
         "http: {enabled: false}\nreport: {enabled: false}\nwatch: {enabled: false}\n" +
         daemon_test::kClosedNetworkSecurity;
}

// The floors of tests/daemon_room_test.cc (what no covariance sees): 0.01 % of the focal length,
// 0.1 px of principal point, 0.01 deg and 0.5 mm of relative pose. Clock offsets, relative to
// the calibration's reference camera (its offset 0): within 6 reported sd + 20 us of the truth's
// clock_offset_ns differences. Timestamps taken as exposure times would be off by the phases and
// latencies (milliseconds): poses degrees and centimetres off.
TEST(DaemonFreeRunningTest, FreeRunningCamerasAreGroupedByTimeAndTheirClocksEstimated) {
  const std::string why = daemon_test::EnterPrivateNetworkNamespace();
  if (!why.empty()) GTEST_SKIP() << "no private network namespace: " << why;
  for (const std::string& p : {daemon_test::PlumbdPath(), daemon_test::PlumbPath()}) {
    if (::access(p.c_str(), X_OK) != 0) GTEST_SKIP() << p << " is not built";
  }
  const std::string dir = daemon_test::FreshDir("daemon_free_running");
  Child plumbd;
  daemon_test::RoomRun run;
  daemon_test::RunRoomUntilCalibrated(dir, kRoom, Config(dir + "/room.yaml"), seconds(120), &plumbd,
                                      &run);
  if (HasFatalFailure()) return;
  EXPECT_EQ(run.message.num_cameras, 4);
  const Calibration* c = &run.calibration;
  const nlohmann::json& truth = run.truth;
  truth_check::Floors floors;
  floors.focal_fraction = 1e-4;
  floors.principal_point_px = 0.1;
  floors.rotation_deg = 0.01;
  floors.position_mm = 0.5;
  truth_check::ExpectMatchesTruth(*c, truth, floors, "plumbd on free-running cameras");

  // The clocks: the reference camera has offset 0 and sd 0; every other one is estimated.
  std::map<std::string, double> true_offset;
  for (const auto& t : truth.at("cameras")) {
    true_offset[t.at("id").get<std::string>()] = t.at("clock_offset_ns").get<double>();
  }
  const CameraCalibration* reference = nullptr;
  for (const CameraCalibration& cam : c->cameras) {
    if (cam.time_offset_ns == 0.0 && cam.time_offset_stddev_ns == 0.0) reference = &cam;
  }
  ASSERT_NE(reference, nullptr) << "no camera holds the reference clock";
  double worst_us = 0;
  for (const CameraCalibration& cam : c->cameras) {
    if (&cam == reference) continue;
    ASSERT_TRUE(true_offset.count(cam.camera.id)) << cam.camera.id;
    const double truth_ns = true_offset[cam.camera.id] - true_offset[reference->camera.id];
    const double error_ns = std::abs(cam.time_offset_ns - truth_ns);
    EXPECT_GT(cam.time_offset_stddev_ns, 0) << cam.camera.id;
    EXPECT_LE(error_ns, 6 * cam.time_offset_stddev_ns + 20e3)
        << cam.camera.id << ": offset " << cam.time_offset_ns << " ns, true " << truth_ns
        << " ns, sd " << cam.time_offset_stddev_ns << " ns";
    worst_us = std::max(worst_us, error_ns / 1e3);
  }
  std::printf("clock offsets within %.1f us of the truth\n", worst_us);
  RecordProperty("worst_offset_error_us", std::to_string(worst_us));
  plumbd.Signal(SIGTERM);
  EXPECT_NE(plumbd.Wait(seconds(20)), -1);
}

}  // namespace
}  // namespace plumb
