// SPDX-License-Identifier: Apache-2.0
// Integration tests of plumbd in role `solver`, as a separate process inside a private network
// namespace with real LCM UDP multicast: commands and status, persistence across SIGKILL,
// bad input on every subscribed channel, the systemd notify protocol, a full disk, config
// reload, and a malformed config. The observations are what a capture host would publish for a
// simulated 8-camera room.
#include <gtest/gtest.h>
#include <sys/mount.h>
#include <sys/un.h>

#include <random>
#include <set>

#include "daemon/event_log.h"
#include "tests/daemon_test_support.h"

namespace plumb {
namespace {

using daemon_test::Child;
using daemon_test::FreshDir;
using daemon_test::MakeSimulatedRoom;
using daemon_test::Peer;
using std::chrono::milliseconds;
using std::chrono::seconds;

class DaemonSolverTest : public daemon_test::DaemonTest {
 protected:
  // Starts plumbd with `yaml` as its config file.
  void StartDaemon(Child* child, const std::string& yaml,
                   const std::map<std::string, std::string>& env = {},
                   const std::string& log_name = "plumbd.log") {
    ASSERT_TRUE(StartPlumbd(child, yaml, env, log_name));
  }
  // Waits until the daemon publishes status (it is ready).
  bool WaitReady(Peer* peer, const std::string& name, Child* child) {
    return peer->WaitFor([&] { return peer->LastStatus(name).has_value() || !child->Running(); },
                         seconds(20)) &&
           child->Running();
  }
  // Sum of the per-camera "frames" of the status: observations received (role solver).
  static int64_t Received(const status_v2_t& s) {
    int64_t n = 0;
    for (int64_t f : s.frames) n += f;
    return n;
  }
};

TEST_F(DaemonSolverTest, CommandsStateMachineAndStatus) {
  const auto room = MakeSimulatedRoom(60, 11, 0.2);
  Child plumbd;
  StartDaemon(&plumbd, daemon_test::SolverConfigYaml(room.dataset.rig, "solver-a",
                                                     "collection: {auto_solve: false}\n"));
  Peer peer;
  ASSERT_TRUE(peer.good());
  ASSERT_TRUE(WaitReady(&peer, "solver-a", &plumbd)) << plumbd.Log();
  EXPECT_EQ(peer.LastStatus("solver-a")->state, +status_t::STATE_IDLE);
  EXPECT_EQ(peer.LastStatus("solver-a")->num_cameras, 8);
  EXPECT_EQ(peer.LastStatus("solver-a")->last_calibration_id, -1);

  // Status arrives at 1 Hz by itself.
  const int64_t before = peer.status_count();
  peer.WaitFor([] { return false; }, milliseconds(2500));
  EXPECT_GE(peer.status_count() - before, 2);
  EXPECT_LE(peer.status_count() - before, 4);

  // Observations while idle are not collected.
  for (size_t i = 0; i < 40; ++i) peer.Publish("PLUMB_OBSERVATIONS", room.messages[i]);
  peer.Command(command_t::STATUS, 1);
  auto reply = peer.WaitReply("solver-a", 1);
  ASSERT_TRUE(reply);
  EXPECT_EQ(Received(*reply), 0);

  peer.Command(command_t::START, 2, "0");
  reply = peer.WaitReply("solver-a", 2);
  ASSERT_TRUE(reply) << plumbd.Log();
  EXPECT_EQ(reply->state, +status_t::STATE_COLLECTING);
  for (const auto& m : room.messages) {
    peer.Publish("PLUMB_OBSERVATIONS", m);
    peer.lcm().handleTimeout(0);
  }
  ASSERT_TRUE(peer.WaitFor(
      [&] {
        auto s = peer.LastStatus("solver-a");
        return s && Received(*s) == static_cast<int64_t>(room.messages.size());
      },
      seconds(10)))
      << "received " << Received(*peer.LastStatus("solver-a")) << " of " << room.messages.size();

  // A command for another instance is ignored; one for us by name is answered.
  peer.Command(command_t::STOP, 3, "", "someone-else");
  EXPECT_FALSE(peer.WaitReply("solver-a", 3, milliseconds(1500)));
  peer.Command(command_t::STOP, 4, "", "solver-a");
  reply = peer.WaitReply("solver-a", 4);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->state, +status_t::STATE_IDLE);
  EXPECT_EQ(reply->instants_collected, 60);  // Stop flushes the last instants.
  for (int i = 0; i < reply->num_cameras; ++i) {
    EXPECT_GT(reply->observations[static_cast<size_t>(i)], 0);
    EXPECT_GT(reply->coverage[static_cast<size_t>(i)], 0.0f);
  }

  // Start with a bad hanging argument is refused.
  peer.Command(command_t::START, 5, "minus-one");
  reply = peer.WaitReply("solver-a", 5);
  ASSERT_TRUE(reply);
  EXPECT_NE(reply->message.find("refused"), std::string::npos);
  EXPECT_EQ(reply->state, +status_t::STATE_IDLE);

  // Reset discards (into the history); the count goes back to 0.
  peer.Command(command_t::RESET, 6);
  reply = peer.WaitReply("solver-a", 6);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->instants_collected, 0);
  bool archived = false;
  for (const auto& e : std::filesystem::directory_iterator(state_ + "/history")) {
    archived |= e.path().filename().string().rfind("observations-", 0) == 0;
  }
  EXPECT_TRUE(archived);

  // SIGTERM: clean exit.
  plumbd.Signal(SIGTERM);
  const int st = plumbd.Wait(seconds(10));
  ASSERT_NE(st, -1);
  EXPECT_TRUE(WIFEXITED(st) && WEXITSTATUS(st) == 0) << plumbd.Log();
}

TEST_F(DaemonSolverTest, SeveralCaptureHostsFeedOneSolver) {
  // Cameras 0-3 on host "left", 4-7 on host "right", published interleaved as two hosts would.
  const auto room = MakeSimulatedRoom(40, 17, 0.2);
  Child plumbd;
  StartDaemon(&plumbd, daemon_test::SolverConfigYaml(room.dataset.rig, "solver-m",
                                                     "collection: {auto_solve: false}\n"));
  Peer peer;
  ASSERT_TRUE(WaitReady(&peer, "solver-m", &plumbd)) << plumbd.Log();
  peer.Command(command_t::START, 1);
  ASSERT_TRUE(peer.WaitReply("solver-m", 1));
  std::vector<bead_observation_t> left, right;
  for (bead_observation_t m : room.messages) {
    const bool is_left = m.camera_id < "cam4";
    m.source = is_left ? "left" : "right";
    (is_left ? left : right).push_back(m);
  }
  // The right host lags the left one by a few instants, as a slower network would.
  size_t l = 0, r = 0;
  while (l < left.size() || r < right.size()) {
    if (l < left.size()) peer.Publish("PLUMB_OBSERVATIONS", left[l++]);
    if (l > 12 && r < right.size()) peer.Publish("PLUMB_OBSERVATIONS", right[r++]);
  }
  ASSERT_TRUE(peer.WaitFor(
      [&] {
        auto s = peer.LastStatus("solver-m");
        return s && Received(*s) == static_cast<int64_t>(room.messages.size());
      },
      seconds(10)));
  peer.Command(command_t::STOP, 2);
  auto reply = peer.WaitReply("solver-m", 2);
  ASSERT_TRUE(reply);
  // One instant per simulated instant (the two halves were joined), every camera in each
  // (those that saw at least min_beads = 3 beads).
  std::map<std::pair<int, int64_t>, int> beads;
  for (const BeadPoint& p : room.dataset.points) ++beads[{p.camera.value(), p.instant.value()}];
  std::map<std::string, int64_t> per_camera;
  std::set<int64_t> instants;
  for (const auto& [key, n] : beads) {
    if (n < 3) continue;
    ++per_camera[room.dataset.rig.cameras[static_cast<size_t>(key.first)].id];
    instants.insert(key.second);
  }
  EXPECT_EQ(reply->instants_collected, static_cast<int64_t>(instants.size()));
  for (int i = 0; i < reply->num_cameras; ++i) {
    EXPECT_EQ(reply->observations[static_cast<size_t>(i)],
              per_camera[reply->camera_ids[static_cast<size_t>(i)]])
        << reply->camera_ids[static_cast<size_t>(i)];
  }
}

TEST_F(DaemonSolverTest, SigkillMidCollectionKeepsEveryObservation) {
  const auto room = MakeSimulatedRoom(80, 12, 0.2);
  const std::string yaml =
      daemon_test::SolverConfigYaml(room.dataset.rig, "solver-k",
                                    "collection: {auto_solve: false}\npersistence: {fsync_every: "
                                    "100000, fsync_interval_s: 60}\n");
  const size_t half = room.messages.size() / 2;
  {
    Child plumbd;
    StartDaemon(&plumbd, yaml);
    Peer peer;
    ASSERT_TRUE(WaitReady(&peer, "solver-k", &plumbd)) << plumbd.Log();
    peer.Command(command_t::START, 1);
    ASSERT_TRUE(peer.WaitReply("solver-k", 1));
    for (size_t i = 0; i < half; ++i) peer.Publish("PLUMB_OBSERVATIONS", room.messages[i]);
    ASSERT_TRUE(peer.WaitFor(
        [&] {
          auto s = peer.LastStatus("solver-k");
          return s && Received(*s) == static_cast<int64_t>(half);
        },
        seconds(10)));
    // No fsync has happened (batch of 100000, 60 s): the kill must still lose nothing.
    plumbd.Signal(SIGKILL);
    ASSERT_NE(plumbd.Wait(seconds(5)), -1);
  }
  // Every observation sent before the kill is in the log, byte for byte.
  auto log = plumbd::ReadEventLog(state_ + "/observations.lcmlog");
  ASSERT_TRUE(log.ok()) << log.status().ToString();
  ASSERT_EQ(log->events.size(), half);
  EXPECT_EQ(log->valid_bytes, log->file_bytes);
  std::multiset<std::vector<uint8_t>> sent, kept;
  for (size_t i = 0; i < half; ++i) sent.insert(plumbd::Encode(room.messages[i]));
  for (const auto& e : log->events) kept.insert(e.data);
  EXPECT_TRUE(sent == kept);

  // Restarted, it resumes collecting with every observation, and goes on.
  Child plumbd;
  StartDaemon(&plumbd, yaml, {}, "plumbd2.log");
  Peer peer;
  ASSERT_TRUE(WaitReady(&peer, "solver-k", &plumbd)) << plumbd.Log();
  auto s = peer.LastStatus("solver-k");
  EXPECT_EQ(s->state, +status_t::STATE_COLLECTING);
  EXPECT_EQ(Received(*s), static_cast<int64_t>(half));
  for (size_t i = half; i < room.messages.size(); ++i) {
    peer.Publish("PLUMB_OBSERVATIONS", room.messages[i]);
  }
  ASSERT_TRUE(peer.WaitFor(
      [&] {
        auto st = peer.LastStatus("solver-k");
        return st && Received(*st) == static_cast<int64_t>(room.messages.size());
      },
      seconds(10)));
  peer.Command(command_t::STOP, 3);
  auto reply = peer.WaitReply("solver-k", 3);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->instants_collected, 80);
  EXPECT_NE(plumbd.Log().find("resumed " + std::to_string(half) + " observations"),
            std::string::npos)
      << plumbd.Log();
}

TEST_F(DaemonSolverTest, BadInputOnEverySubscribedChannelIsCountedNeverFatal) {
  const auto room = MakeSimulatedRoom(10, 13, 0.2);
  Child plumbd;
  StartDaemon(&plumbd, daemon_test::SolverConfigYaml(room.dataset.rig, "solver-b",
                                                     "collection: {auto_solve: false}\n"));
  Peer peer;
  ASSERT_TRUE(WaitReady(&peer, "solver-b", &plumbd)) << plumbd.Log();
  peer.Command(command_t::START, 1);
  ASSERT_TRUE(peer.WaitReply("solver-b", 1));

  std::mt19937 rng(99);
  int sent_bad = 0;
  const std::vector<std::string> channels = {"PLUMB_OBSERVATIONS", "PLUMB_COMMAND", "PLUMB_STATUS"};
  const auto valid_obs = plumbd::Encode(room.messages[0]);
  command_t cmd;
  cmd.request_id = 77;
  cmd.command = command_t::START;
  const auto valid_cmd = plumbd::Encode(cmd);
  for (int i = 0; i < 300; ++i) {
    std::vector<uint8_t> b;
    switch (i % 3) {
      case 0:  // Random bytes.
        b.resize(rng() % 300);
        for (auto& x : b) x = static_cast<uint8_t>(rng());
        break;
      case 1:  // A truncated valid message.
        b = (i % 2) ? valid_obs : valid_cmd;
        b.resize(rng() % b.size());
        break;
      case 2:  // A valid fingerprint with a lying length field (num_beads / string length).
        b = (i % 2) ? valid_obs : valid_cmd;
        b[b.size() / 2] = 0x7f;
        b.resize(b.size() - 1);
        break;
    }
    peer.PublishRaw(channels[static_cast<size_t>(i) % channels.size()], b);
    ++sent_bad;
    if (i % 20 == 0) peer.lcm().handleTimeout(1);
  }
  // Garbage fields in well-formed messages: unknown command, unprintable target, an
  // observation with NaN, an observation of a camera that is not in the rig.
  command_t unknown;
  unknown.request_id = 8;
  unknown.command = 42;
  peer.Publish("PLUMB_COMMAND", unknown);
  command_t garbage;
  garbage.request_id = 9;
  garbage.command = command_t::START;
  garbage.argument = std::string("\x01\x02\x7f", 3);
  peer.Publish("PLUMB_COMMAND", garbage);
  bead_observation_t nan_obs = room.messages[1];
  nan_obs.u[0] = std::nan("");
  peer.Publish("PLUMB_OBSERVATIONS", nan_obs);
  bead_observation_t stranger = room.messages[2];
  stranger.camera_id = "cam-from-nowhere";
  peer.Publish("PLUMB_OBSERVATIONS", stranger);
  const int garbage_messages = 4;

  ASSERT_TRUE(peer.WaitFor(
      [&] {
        auto s = peer.LastStatus("solver-b");
        return s && s->bad_messages >= sent_bad + garbage_messages;
      },
      seconds(10)))
      << "bad_messages " << peer.LastStatus("solver-b")->bad_messages << " of "
      << sent_bad + garbage_messages;
  auto s = peer.LastStatus("solver-b");
  EXPECT_EQ(s->bad_messages, sent_bad + garbage_messages);
  std::string warnings;
  for (const auto& w : s->warnings) warnings += w + "\n";
  EXPECT_NE(warnings.find("unknown command 42"), std::string::npos) << warnings;
  EXPECT_NE(warnings.find("cam-from-nowhere"), std::string::npos) << warnings;
  auto reply = peer.WaitReply("solver-b", 8);
  ASSERT_TRUE(reply);
  EXPECT_NE(reply->message.find("refused"), std::string::npos);

  // Still alive, still collecting good data.
  EXPECT_TRUE(plumbd.Running());
  for (const auto& m : room.messages) peer.Publish("PLUMB_OBSERVATIONS", m);
  peer.Command(command_t::STOP, 10);
  reply = peer.WaitReply("solver-b", 10);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->instants_collected, 10);
  EXPECT_TRUE(plumbd.Running());
}

// A notify socket the test owns, as systemd's.
class NotifyListener {
 public:
  explicit NotifyListener(const std::string& path) : path_(path) {
    fd_ = ::socket(AF_UNIX, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    sockaddr_un addr{};
    addr.sun_family = AF_UNIX;
    std::strncpy(addr.sun_path, path.c_str(), sizeof(addr.sun_path) - 1);
    ::unlink(path.c_str());
    ok_ = ::bind(fd_, reinterpret_cast<sockaddr*>(&addr), sizeof(addr)) == 0;
  }
  ~NotifyListener() {
    ::close(fd_);
    ::unlink(path_.c_str());
  }
  bool ok() const { return ok_; }
  // Collects datagrams for `duration`.
  // The messages of `duration`; with `from`, the window opens at the first message containing it
  // (waited for at most 20 s: a loaded machine may take seconds to start plumbd).
  std::vector<std::string> Collect(milliseconds duration, const std::string& from = "") {
    std::vector<std::string> out;
    auto end = std::chrono::steady_clock::now() + (from.empty() ? duration : seconds(20));
    bool open = from.empty();
    while (std::chrono::steady_clock::now() < end) {
      pollfd p{fd_, POLLIN, 0};
      if (::poll(&p, 1, 20) > 0) {
        char buf[4096];
        const ssize_t n = ::recv(fd_, buf, sizeof(buf), 0);
        if (n <= 0) continue;
        std::string m(buf, static_cast<size_t>(n));
        if (!open && m.find(from) != std::string::npos) {
          open = true;
          end = std::chrono::steady_clock::now() + duration;
        }
        if (open) out.push_back(std::move(m));
      }
    }
    return out;
  }

 private:
  std::string path_;
  int fd_ = -1;
  bool ok_ = false;
};

TEST_F(DaemonSolverTest, SystemdNotifyReadyStatusWatchdogStopping) {
  const auto room = MakeSimulatedRoom(5, 14, 0.2);
  NotifyListener notify(dir_ + "/notify.sock");
  ASSERT_TRUE(notify.ok());
  Child plumbd;
  // WATCHDOG_PID is not set: the watchdog is for the service's main process, as systemd does.
  StartDaemon(&plumbd, daemon_test::SolverConfigYaml(room.dataset.rig, "solver-n"),
              {{"NOTIFY_SOCKET", dir_ + "/notify.sock"}, {"WATCHDOG_USEC", "400000"}});
  const auto messages = notify.Collect(milliseconds(2500), "READY=1");
  int ready = 0, watchdog = 0, status = 0;
  for (const std::string& m : messages) {
    ready += m.find("READY=1") != std::string::npos;
    watchdog += m == "WATCHDOG=1";
    status += m.find("STATUS=") != std::string::npos;
  }
  EXPECT_EQ(ready, 1) << plumbd.Log();
  EXPECT_GE(status, 2);
  // Every 100 ms (a quarter of WatchdogSec) over 2.5 s: well above 2 per period.
  EXPECT_GE(watchdog, 10);
  ASSERT_FALSE(messages.empty());
  EXPECT_NE(messages.front().find("READY=1"), std::string::npos) << messages.front();

  plumbd.Signal(SIGTERM);
  const auto last = notify.Collect(milliseconds(1500));
  bool stopping = false;
  for (const std::string& m : last) stopping |= m == "STOPPING=1";
  EXPECT_TRUE(stopping);
  const int st = plumbd.Wait(seconds(10));
  EXPECT_TRUE(st != -1 && WIFEXITED(st) && WEXITSTATUS(st) == 0) << plumbd.Log();
}

TEST_F(DaemonSolverTest, FullDiskPausesCollectionWithAClearErrorAndCorruptsNothing) {
  // Paused with a clear error when the disk fills, resumed by itself once there is room.
  // A private mount namespace with a 48 KiB tmpfs as the state directory.
  if (::unshare(CLONE_NEWNS) != 0) GTEST_SKIP() << "no mount namespace: " << std::strerror(errno);
  if (::mount("none", "/", nullptr, MS_REC | MS_PRIVATE, nullptr) != 0) {
    // EINVAL: "/" is not a mount point (a chroot); a tmpfs mounted here would then propagate to
    // the host's namespace, so the test cannot isolate it.
    ASSERT_EQ(errno, EINVAL) << std::strerror(errno);
    GTEST_SKIP() << "the root is not a mount point (chroot?): cannot make it private";
  }
  std::filesystem::create_directories(state_);
  if (::mount("tmpfs", state_.c_str(), "tmpfs", 0, "size=48k") != 0) {
    GTEST_SKIP() << "cannot mount a tmpfs: " << std::strerror(errno);
  }
  const auto room = MakeSimulatedRoom(150, 15, 0.2);
  Child plumbd;
  StartDaemon(&plumbd, daemon_test::SolverConfigYaml(room.dataset.rig, "solver-d",
                                                     "collection: {auto_solve: false}\n"));
  Peer peer;
  ASSERT_TRUE(WaitReady(&peer, "solver-d", &plumbd)) << plumbd.Log();
  peer.Command(command_t::START, 1);
  ASSERT_TRUE(peer.WaitReply("solver-d", 1));
  for (const auto& m : room.messages) {
    peer.Publish("PLUMB_OBSERVATIONS", m);
    peer.lcm().handleTimeout(0);
  }
  ASSERT_TRUE(peer.WaitFor(
      [&] {
        auto s = peer.LastStatus("solver-d");
        return s && s->state == status_t::STATE_ERROR;
      },
      seconds(10)))
      << plumbd.Log();
  auto s = peer.LastStatus("solver-d");
  EXPECT_NE(s->message.find("No space left on device"), std::string::npos) << s->message;
  EXPECT_NE(s->message.find("collection paused"), std::string::npos) << s->message;
  const int64_t received = Received(*s);
  EXPECT_GT(received, 0);
  EXPECT_LT(received, static_cast<int64_t>(room.messages.size()));

  // The log holds whole events only, exactly those that were accepted.
  auto log = plumbd::ReadEventLog(state_ + "/observations.lcmlog");
  ASSERT_TRUE(log.ok());
  EXPECT_EQ(log->valid_bytes, log->file_bytes);
  EXPECT_EQ(static_cast<int64_t>(log->events.size()), received);

  // Paused: more observations are not taken.
  for (size_t i = 0; i < 20; ++i) peer.Publish("PLUMB_OBSERVATIONS", room.messages[i]);
  peer.WaitFor([] { return false; }, milliseconds(1500));
  EXPECT_EQ(Received(*peer.LastStatus("solver-d")), received);
  EXPECT_TRUE(plumbd.Running());

  // Room again (the tmpfs grows): collection resumes by itself (probed every 2 s), saying why.
  ASSERT_EQ(::mount("tmpfs", state_.c_str(), "tmpfs", MS_REMOUNT, "size=4m"), 0);
  ASSERT_TRUE(peer.WaitFor(
      [&] {
        auto now = peer.LastStatus("solver-d");
        return now && now->state == status_t::STATE_COLLECTING;
      },
      seconds(10)))
      << plumbd.Log();
  EXPECT_NE(peer.LastStatus("solver-d")->message.find("room again"), std::string::npos)
      << peer.LastStatus("solver-d")->message;
  peer.Command(command_t::START, 2);
  auto reply = peer.WaitReply("solver-d", 2);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->state, +status_t::STATE_COLLECTING);
  for (size_t i = 0; i < 20; ++i) peer.Publish("PLUMB_OBSERVATIONS", room.messages[i]);
  ASSERT_TRUE(peer.WaitFor([&] { return Received(*peer.LastStatus("solver-d")) == received + 20; },
                           seconds(10)));
  plumbd.Signal(SIGTERM);
  EXPECT_NE(plumbd.Wait(seconds(10)), -1);
  ::umount2(state_.c_str(), MNT_DETACH);
}

TEST_F(DaemonSolverTest, SighupReloadsTheConfigAndKeepsTheCollection) {
  const auto room = MakeSimulatedRoom(30, 16, 0.2);
  const std::string base = daemon_test::SolverConfigYaml(room.dataset.rig, "solver-h");
  Child plumbd;
  StartDaemon(&plumbd, base + "collection: {auto_solve: false, instants_per_camera: 100}\n");
  Peer peer;
  ASSERT_TRUE(WaitReady(&peer, "solver-h", &plumbd)) << plumbd.Log();
  EXPECT_EQ(peer.LastStatus("solver-h")->instants_target, 100);
  peer.Command(command_t::START, 1);
  ASSERT_TRUE(peer.WaitReply("solver-h", 1));
  for (const auto& m : room.messages) peer.Publish("PLUMB_OBSERVATIONS", m);
  peer.WaitFor([] { return false; }, milliseconds(1500));

  // A broken config is refused with the key; the daemon keeps its running config.
  std::ofstream(dir_ + "/plumbd.yaml") << base << "collection: {instants_per_camera: lots}\n";
  plumbd.Signal(SIGHUP);
  ASSERT_TRUE(peer.WaitFor(
      [&] {
        auto s = peer.LastStatus("solver-h");
        for (const auto& w : s->warnings) {
          if (w.find("collection.instants_per_camera") != std::string::npos) return true;
        }
        return false;
      },
      seconds(10)))
      << plumbd.Log();
  EXPECT_EQ(peer.LastStatus("solver-h")->instants_target, 100);

  std::ofstream(dir_ + "/plumbd.yaml")
      << base << "collection: {auto_solve: false, instants_per_camera: 250}\n";
  plumbd.Signal(SIGHUP);
  ASSERT_TRUE(peer.WaitFor([&] { return peer.LastStatus("solver-h")->instants_target == 250; },
                           seconds(10)))
      << plumbd.Log();
  peer.Command(command_t::STOP, 2);
  auto reply = peer.WaitReply("solver-h", 2);
  ASSERT_TRUE(reply);
  EXPECT_EQ(reply->instants_collected, 30);  // The collection survived the reload.
  EXPECT_TRUE(plumbd.Running());
}

TEST(DaemonConfigCliTest, MalformedConfigFailsNamingTheKey) {
  if (::access(daemon_test::PlumbdPath().c_str(), X_OK) != 0) GTEST_SKIP() << "plumbd not built";
  const std::string dir = FreshDir("malformed_config");
  std::ofstream(dir + "/bad.yaml") << "role: solver\nstring: {bead_distances_m: [0.2, 0.1]}\n";
  std::string out;
  int code = daemon_test::RunCommand(
      {daemon_test::PlumbdPath(), "--config", dir + "/bad.yaml", "--check-config"}, &out);
  EXPECT_EQ(code, 1) << out;
  EXPECT_NE(out.find("bad.yaml"), std::string::npos) << out;
  EXPECT_NE(out.find("string.bead_distances_m"), std::string::npos) << out;

  std::ofstream(dir + "/typo.yaml") << "rol: all\n";
  code = daemon_test::RunCommand({daemon_test::PlumbdPath(), "--config", dir + "/typo.yaml"}, &out);
  EXPECT_EQ(code, 1);
  EXPECT_NE(out.find("typo.yaml:1: unknown key 'rol' (did you mean 'role'?)"), std::string::npos)
      << out;

  code = daemon_test::RunCommand(
      {daemon_test::PlumbdPath(), "--config", "default", "--check-config"}, &out);
  EXPECT_EQ(code, 0) << out;
  code = daemon_test::RunCommand({daemon_test::PlumbdPath(), "--bogus-flag"}, &out);
  EXPECT_EQ(code, 2);
}

}  // namespace
}  // namespace plumb
