// SPDX-License-Identifier: Apache-2.0
// plumbd's bumped-camera watch in role all, end to end in a private network namespace: the
// synthetic backend renders a small room in real time, plumbd's own trackers feed the watch of
// the room's calibration (its ground truth, in the state directory), and a camera turned by the
// fault file's bump line mid-run (0.2 degrees) is flagged as moved, the others are not.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <regex>

#include "capture/synthetic/synthetic_backend.h"
#include "solver/io/calibration_json.h"
#include "tests/daemon_test_support.h"

namespace plumb {
namespace {

using daemon_test::Child;
using std::chrono::milliseconds;
using std::chrono::seconds;

// 8 cameras of 320x240 at 50 fps on a ring, a 4-bead string swinging.
constexpr const char* kRoom = R"(
seed: 11
cameras:
  count: 8
  image_size: [320, 240]
  focal_length_px: 330
  frame_rate_hz: 50
  exposure_us: 1000
string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0]}
render: {distractors: {count: 0}}
)";

// The room's true calibration, as a solve would have published it.
Calibration TrueCalibration(const std::string& room) {
  auto backend = BackendRegistry::Global().Create("synthetic");
  EXPECT_TRUE(backend.ok());
  EXPECT_TRUE((*backend)->Initialize({{"room", room}}).ok());
  const auto* synthetic = dynamic_cast<synthetic::SyntheticBackend*>(backend->get());
  Calibration c;
  c.success = true;
  c.calibration_id = "truth";
  for (const sim::SimCamera& s : synthetic->world()->scene().cameras) {
    CameraCalibration cam;
    cam.camera = s.info;
    cam.intrinsics = s.intrinsics;
    cam.cam_from_world = s.cam_from_world;
    cam.calibrated = true;
    cam.rms_px = 0.1;
    c.cameras.push_back(cam);
  }
  return c;
}

// The documented delay (watch: in plumbd.yaml; solver/network/pose_watch.h): a camera's test
// looks at the median residual of its last window_instants (60) instants and flags it after
// confirm_instants (5) failed tests in a row, so a bump shows after about 30 + 5 instants; at
// one instant per track_interval_s = 0.02 s that is 0.7 s (measured 0.5-0.8 s). The test allows
// 3 s, 150 instants, inside the issue's 200. Eight cameras, the issue's room. (Four cameras on a
// ring once flagged a partner too, 1 run in 20; the watch now isolates the moved camera among
// its partners and refuses to triangulate from two cameras facing each other: PoseWatch.
// APartnerFailingWorseThanTheMovedCameraIsNotFlagged. This test with four cameras passed 20 of
// 20 runs after that, and 90 of 90 before it: the 1 in 20 did not come back on this machine.)
TEST(DaemonBumpTest, RoleAllFlagsTheBumpedCameraAndNotTheOthers) {
  const std::string why = daemon_test::EnterPrivateNetworkNamespace();
  if (!why.empty()) GTEST_SKIP() << "no private network namespace: " << why;
  if (::access(daemon_test::PlumbdPath().c_str(), X_OK) != 0) GTEST_SKIP() << "no plumbd";
  const std::string dir = daemon_test::FreshDir("daemon_bump");
  const std::string room = dir + "/room.yaml", faults = dir + "/faults.txt";
  std::ofstream(room) << kRoom;
  std::ofstream(faults) << "\n";
  std::filesystem::create_directories(dir + "/state");
  ASSERT_TRUE(WriteCalibrationJson(dir + "/state/calibration.json", TrueCalibration(room)).ok());
  std::ofstream(dir + "/plumbd.yaml")
      << "name: plumbd-bump\nrole: all\nlog_level: info\n"
         "string: {bead_distances_m: [0.25, 0.5, 0.75, 1.0]}\n"
         "backends:\n  synthetic: {room: "
      << room << ", realtime: true, fault_file: " << faults
      << "}\n"
         "cameras:\n  - {backend: synthetic, device: \"*\"}\n"
         "collection: {start_on_boot: false}\n"
         "http: {enabled: false}\nreport: {enabled: false}\n"
         "watch: {enabled: true, repair: false, track_interval_s: 0.02}\n"
      << daemon_test::kClosedNetworkSecurity;
  Child plumbd;
  ASSERT_TRUE(plumbd.Start(
      {daemon_test::PlumbdPath(), "--config", dir + "/plumbd.yaml", "--state-dir", dir + "/state"},
      dir + "/plumbd.log"));
  auto wait_log = [&](const std::string& text, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end && plumbd.Running()) {
      if (plumbd.Log().find(text) != std::string::npos) return true;
      std::this_thread::sleep_for(milliseconds(50));
    }
    return false;
  };
  ASSERT_TRUE(wait_log("ready:", seconds(10))) << plumbd.Log();
  // Undisturbed for a while (a full window per camera): no alarm. PLUMB_BUMP_TEST_UNDISTURBED_S
  // makes this phase longer: 600 is the issue's 10-minute run of the undisturbed room.
  const char* undisturbed_env = std::getenv("PLUMB_BUMP_TEST_UNDISTURBED_S");
  const double undisturbed_s = undisturbed_env != nullptr ? std::atof(undisturbed_env) : 1.0;
  std::this_thread::sleep_for(milliseconds(static_cast<int64_t>(1000 * undisturbed_s)));
  ASSERT_TRUE(plumbd.Running()) << plumbd.Log();
  const std::string quiet_log = plumbd.Log();
  size_t false_alarms = 0;
  for (size_t at = quiet_log.find("moved since calibration"); at != std::string::npos;
       at = quiet_log.find("moved since calibration", at + 1)) {
    ++false_alarms;
  }
  std::printf("undisturbed %.0f s: %zu false alarms\n", undisturbed_s, false_alarms);
  EXPECT_EQ(false_alarms, 0u) << quiet_log;
  const auto bumped = std::chrono::steady_clock::now();
  std::ofstream(faults) << "bump cam1 yaw_deg 0.2\n";  // The issue's 0.2 degrees: 1.15 px.
  ASSERT_TRUE(wait_log("camera cam1 moved since calibration truth", seconds(3))) << plumbd.Log();
  const double delay_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - bumped).count();
  std::printf("cam1 flagged %.2f s after its bump\n", delay_s);
  std::this_thread::sleep_for(milliseconds(300));
  const std::string log = plumbd.Log();
  for (const char* other : {"cam0", "cam2", "cam3", "cam4", "cam5", "cam6", "cam7"}) {
    EXPECT_EQ(log.find(std::string("camera ") + other + " moved"), std::string::npos) << log;
  }
  plumbd.Signal(SIGTERM);
  EXPECT_NE(plumbd.Wait(seconds(10)), -1);
}

}  // namespace
}  // namespace plumb
