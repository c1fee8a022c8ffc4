// SPDX-License-Identifier: Apache-2.0
// `plumb solve --observations run.lcmlog`: a recording made by LCM's own lcm-logger of the
// observations on the wire (private network namespace), and the observation log plumbd keeps in
// its state directory, both calibrate through the real `plumb` binary like an OBS.csv would.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>

#include "daemon/event_log.h"
#include "tests/daemon_test_support.h"

namespace plumb {
namespace {

using daemon_test::Child;
using daemon_test::FreshDir;
using std::chrono::milliseconds;
using std::chrono::seconds;

std::string RigYaml(const Rig& rig) {
  std::string y = "string:\n  bead_distances_m: [";
  for (size_t i = 0; i < rig.string.bead_distances_m.size(); ++i) {
    y += (i ? ", " : "") + std::to_string(rig.string.bead_distances_m[i]);
  }
  y += "]\ncameras:\n";
  for (const CameraInfo& c : rig.cameras) {
    y += "  - id: " + c.id + "\n    image_size: [" + std::to_string(c.width) + ", " +
         std::to_string(c.height) + "]\n";
  }
  return y;
}

// Solves with the real CLI and checks the intrinsics against the truth within 5 of the standard
// deviations the solver reports (one camera with the room's radial distortion, ~200 instants at
// 0.2 px noise, the string covering a fifth of the image: a few pixels on the focal length).
void SolveAndCheck(const std::string& observations, const std::string& dir,
                   const sim::SimCamera& truth) {
  std::string out;
  const int code = daemon_test::RunCommand(
      {daemon_test::PlumbPath(), "solve", "--observations", observations, "--rig",
       dir + "/RIG.yaml", "--out", dir + "/CALIB.json", "--distortion", "k1k2"},
      &out);
  ASSERT_EQ(code, 0) << out;
  const nlohmann::json j = nlohmann::json::parse(daemon_test::ReadFile(dir + "/CALIB.json"));
  const auto& cam = j.at("cameras").at(0);
  const auto& K = cam.at("K");
  const auto& sd = cam.at("K_stddev");
  const double expected[4] = {truth.intrinsics.fx, truth.intrinsics.fy, truth.intrinsics.cx,
                              truth.intrinsics.cy};
  const double got[4] = {K[0][0].get<double>(), K[1][1].get<double>(), K[0][2].get<double>(),
                         K[1][2].get<double>()};
  const char* names[4] = {"fx", "fy", "cx", "cy"};
  for (int k = 0; k < 4; ++k) {
    const double s = sd.at(names[k]).get<double>();
    ASSERT_GT(s, 0.0) << names[k];
    EXPECT_LT(s, 0.01 * truth.intrinsics.fx) << names[k];  // A real constraint, not a shrug.
    EXPECT_NEAR(got[k], expected[k], 5 * s) << names[k] << "\n" << out;
  }
}

TEST(DaemonLcmlogTest, PlumbSolveReadsALogRecordedByLcmLogger) {
  const std::string why = daemon_test::EnterPrivateNetworkNamespace();
  if (!why.empty()) GTEST_SKIP() << "no private network namespace: " << why;
  const std::string logger = daemon_test::SourceDir() + "/.venv/bin/lcm-logger";
  if (::access(logger.c_str(), X_OK) != 0) GTEST_SKIP() << "no lcm-logger in .venv";
  if (::access(daemon_test::PlumbPath().c_str(), X_OK) != 0) GTEST_SKIP() << "plumb not built";
  const std::string dir = FreshDir("lcmlog_logger");
  const auto room = daemon_test::MakeSimulatedRoom(200, 31, 0.2, /*num_cameras=*/1);
  ASSERT_FALSE(room.messages.empty());
  std::ofstream(dir + "/RIG.yaml") << RigYaml(room.dataset.rig);

  const std::string url = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";
  Child recorder;
  ASSERT_TRUE(
      recorder.Start({logger, "--lcm-url=" + url, "-f", dir + "/run.lcmlog"}, dir + "/logger.log"));
  daemon_test::Peer peer(url);
  ASSERT_TRUE(peer.good());
  peer.WaitFor([] { return false; }, milliseconds(700));  // The logger subscribes.
  // Other traffic on the bus is recorded too and must be skipped.
  peer.Command(command_t::START, 1);
  for (const auto& m : room.messages) {
    peer.Publish("PLUMB_OBSERVATIONS", m);
    std::this_thread::sleep_for(std::chrono::microseconds(300));
  }
  peer.WaitFor([] { return false; }, milliseconds(700));
  recorder.Signal(SIGINT);
  ASSERT_NE(recorder.Wait(seconds(10)), -1) << recorder.Log();

  auto log = plumbd::ReadEventLog(dir + "/run.lcmlog");
  ASSERT_TRUE(log.ok()) << log.status().ToString() << recorder.Log();
  // UDP is lossy: lcm-logger may miss a few of a burst. Whatever it kept must calibrate.
  EXPECT_LE(log->events.size(), room.messages.size() + 1);
  ASSERT_GE(log->events.size(), room.messages.size() * 8 / 10) << recorder.Log();
  SolveAndCheck(dir + "/run.lcmlog", dir, room.scene.cameras[0]);
}

TEST(DaemonLcmlogTest, PlumbSolveReadsThePlumbdObservationLog) {
  if (::access(daemon_test::PlumbPath().c_str(), X_OK) != 0) GTEST_SKIP() << "plumb not built";
  const std::string dir = FreshDir("lcmlog_state");
  const auto room = daemon_test::MakeSimulatedRoom(200, 32, 0.2, /*num_cameras=*/1);
  std::ofstream(dir + "/RIG.yaml") << RigYaml(room.dataset.rig);
  {
    auto w = plumbd::EventLogWriter::Open(dir + "/observations.lcmlog");
    ASSERT_TRUE(w.ok());
    for (const auto& m : room.messages) {
      const auto b = plumbd::Encode(m);
      ASSERT_TRUE((*w)->Append("PLUMB_OBSERVATIONS", 1, b.data(), b.size()).ok());
    }
  }
  SolveAndCheck(dir + "/observations.lcmlog", dir, room.scene.cameras[0]);

  // A log without observations is refused with a message naming it.
  {
    auto w = plumbd::EventLogWriter::Open(dir + "/empty.lcmlog");
    ASSERT_TRUE(w.ok());
    const std::vector<uint8_t> junk = {1, 2, 3, 4};
    ASSERT_TRUE((*w)->Append("OTHER", 1, junk.data(), junk.size()).ok());
  }
  std::string out;
  EXPECT_EQ(daemon_test::RunCommand(
                {daemon_test::PlumbPath(), "solve", "--observations", dir + "/empty.lcmlog",
                 "--rig", dir + "/RIG.yaml", "--out", dir + "/x.json"},
                &out),
            1);
  EXPECT_NE(out.find("empty.lcmlog"), std::string::npos) << out;
}

}  // namespace
}  // namespace plumb
