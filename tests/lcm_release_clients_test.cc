// SPDX-License-Identifier: Apache-2.0
// What the clients of every release see of today's plumbd (proto/README.md): subscribers built
// from each release's .lcm files (proto/released/<release>/, C++ and Python) and from today's
// types listen over real LCM UDP multicast, in a private network namespace, to a plumbd that
// collected, solved and relays two capture hosts (a release-1 one and a current one). Each
// decodes its status layout and the calibration, with the values today's decoders see.
#include <gtest/gtest.h>

#include <cinttypes>
#include <sstream>

#include "tests/daemon_test_support.h"

namespace plumb {
namespace {

using daemon_test::Child;
using daemon_test::Peer;
using std::chrono::milliseconds;
using std::chrono::seconds;
using Lines = std::map<std::string, std::vector<std::string>>;

constexpr char kUrl[] = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304";
constexpr char kSolver[] = "solver-r";

// The `key values` lines of a release client.
Lines Parse(const std::string& output) {
  Lines lines;
  std::istringstream in(output);
  for (std::string line; std::getline(in, line);) {
    std::istringstream fields(line);
    std::string key;
    if (!(fields >> key)) continue;
    std::vector<std::string>& values = lines[key];
    for (std::string v; fields >> v;) values.push_back(v);
  }
  return lines;
}

// The clients' number format (%.17g, or an integer).
template <typename T>
std::string Text(T v) {
  char text[64];
  if constexpr (std::is_floating_point_v<T>) {
    std::snprintf(text, sizeof(text), "%.17g", static_cast<double>(v));
  } else {
    std::snprintf(text, sizeof(text), "%lld", static_cast<long long>(v));
  }
  return text;
}
template <typename Container>
std::vector<std::string> Texts(const Container& values) {
  std::vector<std::string> out;
  out.reserve(values.size());
  for (const auto& v : values) out.push_back(Text(v));
  return out;
}
int Count(const Lines& lines, const std::string& key) {
  auto it = lines.find(key);
  return it == lines.end() || it->second.size() != 1 ? -1 : std::stoi(it->second[0]);
}

// The lines every client must print for the calibration, from what today's decoder received.
Lines ExpectedCalibration(const calibration_t& c) {
  Lines e;
  e["calibration.id"] = {Text(c.calibration_id)};
  e["calibration.status"] = {Text(c.status)};
  e["calibration.rms_px_overall"] = {Text(c.rms_px_overall)};
  for (const auto& in : c.intrinsics) {
    e["calibration.camera_ids"].push_back(in.camera_id);
    for (double v : in.K) e["calibration.K"].push_back(Text(v));
    for (double v : in.distortion) e["calibration.distortion"].push_back(Text(v));
  }
  for (const auto& pose : c.poses) {
    for (double v : pose.q_cam_from_world) e["calibration.q_cam_from_world"].push_back(Text(v));
    for (double v : pose.t_cam_from_world) e["calibration.t_cam_from_world"].push_back(Text(v));
  }
  return e;
}

struct ReleaseClient {
  std::string name;  // e.g. "C++ release 1"
  std::vector<std::string> argv;
  bool legacy_channel;  // Listens on PLUMB_STATUS (release 1), else PLUMB_STATUS_V2.
  bool capture_health;  // Its status type has incomplete / frame_rate_hz / camera_state.
  Child child;
};

class LcmReleaseClientsTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string why = daemon_test::EnterPrivateNetworkNamespace();
    if (!why.empty()) GTEST_SKIP() << "no private network namespace: " << why;
    if (::access(daemon_test::PlumbdPath().c_str(), X_OK) != 0) {
      GTEST_SKIP() << daemon_test::PlumbdPath() << " is not built";
    }
    dir_ = daemon_test::FreshDir("lcm_release_clients");
  }

  // The clients of every release: the C++ ones proto/CMakeLists.txt built, and release_client.py
  // on each release's generated Python types.
  std::vector<std::unique_ptr<ReleaseClient>> Clients() {
    const std::string bin = daemon_test::BinaryDir() + "/proto";
    const std::string python = daemon_test::PythonPath();
    const bool have_python = ::access(python.c_str(), X_OK) == 0;
    if (!have_python) std::printf("no Python at %s: only the C++ clients run\n", python.c_str());
    std::vector<std::unique_ptr<ReleaseClient>> clients;
    auto add = [&](const std::string& name, std::vector<std::string> argv, bool legacy,
                   bool health) {
      const std::string status = legacy ? "PLUMB_STATUS" : "PLUMB_STATUS_V2";
      for (const std::string& a :
           {std::string("--url"), std::string(kUrl), std::string("--status-channel"), status,
            std::string("--calibration-channel"), std::string("PLUMB_CALIBRATION"),
            std::string("--source"), std::string(kSolver), std::string("--seconds"),
            std::string("3.5")}) {
        argv.push_back(a);
      }
      auto c = std::make_unique<ReleaseClient>();
      c->name = name;
      c->argv = std::move(argv);
      c->legacy_channel = legacy;
      c->capture_health = health;
      clients.push_back(std::move(c));
    };
    const std::string script = daemon_test::SourceDir() + "/proto/release_client.py";
    add("C++ release 1", {bin + "/release_client_1"}, true, false);
    if (have_python) {
      add("Python release 1", {python, script, "--types", bin + "/released/1/python"}, true, false);
    }
    add("C++ current (status_v2_t)", {bin + "/release_client_current"}, false, true);
    if (have_python) {
      add("Python current (status_v2_t)",
          {python, script, "--types", bin + "/python", "--status-type", "status_v2_t"}, false,
          true);
    }
    return clients;
  }

  std::string dir_;
};

TEST_F(LcmReleaseClientsTest, EveryReleaseDecodesTheStatusAndCalibrationOfTodaysPlumbd) {
  const auto room = daemon_test::MakeSimulatedRoom(60, 23, 0.2, 4);
  const Rig& rig = room.dataset.rig;
  ASSERT_EQ(rig.cameras.size(), 4u);
  Child plumbd;
  const std::string config = dir_ + "/plumbd.yaml";
  std::ofstream(config) << daemon_test::SolverConfigYaml(
      rig, kSolver, "collection: {auto_solve: false}\npublish: {republish_period_s: 0.5}\n");
  ASSERT_TRUE(
      plumbd.Start({daemon_test::PlumbdPath(), "--config", config, "--state-dir", dir_ + "/state"},
                   dir_ + "/plumbd.log"));
  Peer peer;
  ASSERT_TRUE(peer.good());
  ASSERT_TRUE(
      peer.WaitFor([&] { return peer.LastStatus(kSolver) || !plumbd.Running(); }, seconds(20)) &&
      plumbd.Running())
      << plumbd.Log();

  // Collect, solve: a calibration to publish.
  peer.Command(command_t::START, 1, "0");
  ASSERT_TRUE(peer.WaitReply(kSolver, 1)) << plumbd.Log();
  for (const auto& m : room.messages) {
    peer.Publish("PLUMB_OBSERVATIONS", m);
    peer.lcm().handleTimeout(0);
  }
  ASSERT_TRUE(peer.WaitFor(
      [&] {
        auto s = peer.LastStatus(kSolver);
        int64_t received = 0;
        for (int64_t f : s ? s->frames : std::vector<int64_t>{}) received += f;
        return received == static_cast<int64_t>(room.messages.size());
      },
      seconds(10)))
      << plumbd.Log();
  peer.Command(command_t::SOLVE, 2);
  ASSERT_TRUE(
      peer.WaitFor([&] { return !peer.calibrations().empty() || !plumbd.Running(); }, seconds(240)))
      << plumbd.Log();
  ASSERT_FALSE(peer.calibrations().empty()) << plumbd.Log();

  // Two capture hosts report their cameras: a current one (status_v2_t on PLUMB_STATUS_V2) for
  // cameras 0 and 1, a release-1 one (status_t on PLUMB_STATUS) for cameras 2 and 3.
  status_v2_t current{};
  current.source = "capture-current";
  current.num_cameras = 2;
  current.camera_ids = {rig.cameras[0].id, rig.cameras[1].id};
  current.frames = {500, 501};
  current.drops = {3, 4};
  current.observations = {0, 0};
  current.coverage = {0, 0};
  current.incomplete = {2, 5};
  current.frame_rate_hz = {30.0f, 29.5f};
  current.camera_state = {status_v2_t::CAMERA_RUNNING, status_v2_t::CAMERA_ENDED};
  status_t release1{};
  release1.source = "capture-release1";
  release1.num_cameras = 2;
  release1.camera_ids = {rig.cameras[2].id, rig.cameras[3].id};
  release1.frames = {400, 401};
  release1.drops = {1, 0};
  release1.observations = {0, 0};
  release1.coverage = {0, 0};
  const std::vector<std::string> frames = {"500", "501", "400", "401"};
  const std::vector<std::string> drops = {"3", "4", "1", "0"};
  ASSERT_TRUE(peer.WaitFor(
      [&] {
        peer.Publish("PLUMB_STATUS_V2", current);
        peer.Publish("PLUMB_STATUS", release1);
        auto s = peer.LastStatus(kSolver);
        return s && s->state == status_v2_t::STATE_IDLE && Texts(s->frames) == frames;
      },
      seconds(10)))
      << plumbd.Log();
  const status_v2_t today = *peer.LastStatus(kSolver);
  const calibration_t calibration = peer.calibrations().back();
  ASSERT_EQ(today.last_calibration_id, calibration.calibration_id);

  std::vector<std::unique_ptr<ReleaseClient>> clients = Clients();
  for (auto& c : clients) {
    ASSERT_TRUE(
        c->child.Start(c->argv, dir_ + "/client_" + std::to_string(&c - &clients[0]) + ".log"));
  }
  const Lines expected_calibration = ExpectedCalibration(calibration);
  std::vector<std::string> camera_ids;
  for (const CameraInfo& c : rig.cameras) camera_ids.push_back(c.id);
  for (auto& c : clients) {
    SCOPED_TRACE(c->name);
    const int st = c->child.Wait(seconds(30));
    ASSERT_NE(st, -1) << c->child.Log();
    ASSERT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << c->child.Log();
    Lines out = Parse(c->child.Log());
    std::printf("%-30s status: %2d decoded (%2d of %s), %2d of another layout; calibration: %d\n",
                c->name.c_str(), Count(out, "status.decoded"), Count(out, "status.from_source"),
                kSolver, Count(out, "status.undecodable"), Count(out, "calibration.decoded"));

    // The status: its layout on its channel, at 1 Hz, and nothing else there (one channel,
    // one type: every message on it decodes).
    EXPECT_GE(Count(out, "status.from_source"), 2) << c->child.Log();
    EXPECT_EQ(Count(out, "status.undecodable"), 0) << c->child.Log();
    EXPECT_EQ(out["status.source"], std::vector<std::string>{kSolver});
    EXPECT_EQ(out["status.state"], std::vector<std::string>{Text(today.state)});
    EXPECT_EQ(out["status.instants_target"], std::vector<std::string>{Text(today.instants_target)});
    EXPECT_EQ(out["status.last_calibration_id"],
              std::vector<std::string>{Text(calibration.calibration_id)});
    EXPECT_EQ(out["status.camera_ids"], camera_ids);
    EXPECT_EQ(out["status.frames"], frames);
    EXPECT_EQ(out["status.drops"], drops);
    // The old layouts tell their readers where the current type is.
    EXPECT_EQ(out["status.deprecation_notice"],
              std::vector<std::string>{c->legacy_channel ? "1" : "0"});
    if (c->capture_health) {
      // Relayed from the current host; unknown for the release-1 host's cameras.
      EXPECT_EQ(out["status.incomplete"], (std::vector<std::string>{"2", "5", "0", "0"}));
      EXPECT_EQ(out["status.frame_rate_hz"],
                (std::vector<std::string>{Text(30.0f), Text(29.5f), "0", "0"}));
      EXPECT_EQ(out["status.camera_state"],
                Texts(std::vector<int>{status_v2_t::CAMERA_RUNNING, status_v2_t::CAMERA_ENDED,
                                       status_v2_t::CAMERA_UNKNOWN, status_v2_t::CAMERA_UNKNOWN}));
    } else {
      EXPECT_EQ(out.count("status.camera_state"), 0u);
    }

    // The calibration: calibration_t never changed, every release decodes it exactly.
    EXPECT_GE(Count(out, "calibration.decoded"), 1) << c->child.Log();
    EXPECT_EQ(Count(out, "calibration.undecodable"), 0);
    for (const auto& [key, values] : expected_calibration) {
      EXPECT_EQ(out[key], values) << key;
    }
  }
  plumbd.Signal(SIGTERM);
  EXPECT_NE(plumbd.Wait(seconds(10)), -1);
}

}  // namespace
}  // namespace plumb
