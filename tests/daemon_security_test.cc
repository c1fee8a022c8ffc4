// SPDX-License-Identifier: Apache-2.0
// Integration tests of who may command plumbd and feed it observations, with a real plumbd in a
// private network namespace: the control socket (mode 0660, plumb ctl's default path, clients
// that send garbage, huge lengths or nothing), and signed LCM commands and observations over
// real UDP multicast (signed ones obeyed; forged, replayed, stale, wrong-key and unsigned ones
// refused and counted in status_v3_t, which a subscriber of its own receives).
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/un.h>

#include "daemon/signed_message.h"
#include "tests/daemon_test_support.h"

namespace plumb {
namespace {

using daemon_test::Child;
using daemon_test::FreshDir;
using daemon_test::MakeSimulatedRoom;
using daemon_test::Peer;
using std::chrono::milliseconds;
using std::chrono::seconds;

// A raw client of the control socket: connects; the tests then write what they like.
int Connect(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
  sockaddr_un addr{};
  addr.sun_family = AF_UNIX;
  std::strncpy(addr.sun_path, path.c_str(), sizeof(addr.sun_path) - 1);
  if (::connect(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    ::close(fd);
    return -1;
  }
  return fd;
}

// Everything the server sends until it closes (or `timeout`).
std::string ReadAll(int fd, milliseconds timeout) {
  std::string out;
  const auto end = std::chrono::steady_clock::now() + timeout;
  while (std::chrono::steady_clock::now() < end) {
    pollfd p{fd, POLLIN, 0};
    if (::poll(&p, 1, 50) <= 0) continue;
    char buffer[4096];
    const ssize_t n = ::recv(fd, buffer, sizeof(buffer), 0);
    if (n <= 0) break;
    out.append(buffer, static_cast<size_t>(n));
  }
  return out;
}

std::string FirstLine(const std::string& s) { return s.substr(0, s.find('\n')); }

class DaemonSecurityTest : public daemon_test::DaemonTest {
 protected:
  DaemonSecurityTest() : DaemonTest(/*needs_plumb=*/true) {}
  void SetUp() override {
    DaemonTest::SetUp();
    if (IsSkipped()) return;
    socket_ = dir_ + "/plumbd.sock";
    key_ = dir_ + "/plumbd.key";
    std::ofstream(key_) << "6f2b1c0e9d8a7b6c5d4e3f2a1b0c9d8e7f6a5b4c3d2e1f0a9b8c7d6e5f4a3b2c\n";
    ASSERT_EQ(::chmod(key_.c_str(), 0600), 0);
  }

  void StartDaemon(Child* child, const std::string& yaml,
                   const std::map<std::string, std::string>& env = {}) {
    ASSERT_TRUE(StartPlumbd(child, yaml, env));
  }
  bool WaitReady(Peer* peer, const std::string& name, Child* child) {
    return peer->WaitFor([&] { return peer->LastStatusV3(name).has_value() || !child->Running(); },
                         seconds(20)) &&
           child->Running();
  }
  // `plumb ctl <args>`: exit code and output.
  int Ctl(const std::vector<std::string>& args, std::string* out) {
    std::vector<std::string> argv = {daemon_test::PlumbPath(), "ctl"};
    argv.insert(argv.end(), args.begin(), args.end());
    return daemon_test::RunCommand(argv, out, seconds(30));
  }

  std::string socket_, key_;
};

TEST_F(DaemonSecurityTest, ControlSocketObeysPlumbCtlAndSurvivesBadClients) {
  const auto room = MakeSimulatedRoom(20, 5, 0.2);
  Peer peer;
  ASSERT_TRUE(peer.good());
  Child plumbd;
  StartDaemon(&plumbd,
              daemon_test::SolverConfigYaml(room.dataset.rig, "solver-s",
                                            "security: {control_socket: " + socket_ + "}\n"));
  ASSERT_TRUE(WaitReady(&peer, "solver-s", &plumbd)) << plumbd.Log();

  // Owner and group only.
  struct stat st {};
  ASSERT_EQ(::lstat(socket_.c_str(), &st), 0);
  EXPECT_TRUE(S_ISSOCK(st.st_mode));
  EXPECT_EQ(st.st_mode & 0777, 0660u);

  std::string out;
  EXPECT_EQ(Ctl({"start", "--hanging", "3", "--socket", socket_}, &out), 0) << out;
  EXPECT_NE(out.find("ok: start: collecting, hanging 3"), std::string::npos) << out;
  EXPECT_NE(out.find("solver-s: collecting"), std::string::npos) << out;
  // plumb ctl finds the socket through the config too.
  EXPECT_EQ(Ctl({"status", "--config", dir_ + "/plumbd.yaml"}, &out), 0) << out;
  EXPECT_NE(out.find("refused over LCM: unsigned 0"), std::string::npos) << out;
  EXPECT_NE(plumbd.Log().find("control socket: start from uid " + std::to_string(::getuid())),
            std::string::npos)
      << plumbd.Log();

  // Bad clients: nothing ever sent (more than the server serves at once), a huge length,
  // garbage, a truncated frame. None blocks the daemon: its status keeps coming at 1 Hz.
  const int huge = Connect(socket_);
  const uint8_t huge_length[4] = {0xff, 0xff, 0xff, 0xf0};
  ASSERT_EQ(::send(huge, huge_length, 4, MSG_NOSIGNAL), 4);
  EXPECT_EQ(FirstLine(ReadAll(huge, seconds(3))),
            "refused: a request of 4294967280 bytes (1..16384 expected: a length-prefixed "
            "encoded command_t)");
  ::close(huge);
  std::vector<int> silent;
  silent.reserve(12);
  for (int i = 0; i < 12; ++i) silent.push_back(Connect(socket_));
  const int64_t statuses = peer.status_count();
  peer.WaitFor([] { return false; }, milliseconds(1500));
  EXPECT_GE(peer.status_count(), statuses + 1) << "the main loop stalled";
  int busy = 0, dropped = 0;
  for (int fd : silent) {
    const std::string got = ReadAll(fd, seconds(3));  // Closed by the server's timeout.
    busy += FirstLine(got) == "refused: too many control connections" ? 1 : 0;
    dropped += got.empty() ? 1 : 0;
    ::close(fd);
  }
  EXPECT_EQ(busy + dropped, 12);
  EXPECT_GE(busy, 12 - 8);  // At most max_clients (8) wait for their timeout.
  const int garbage = Connect(socket_);
  const uint8_t frame[] = {0, 0, 0, 6, 'h', 'e', 'l', 'l', 'o', '!'};
  ASSERT_EQ(::send(garbage, frame, sizeof(frame), MSG_NOSIGNAL), 10);
  EXPECT_EQ(FirstLine(ReadAll(garbage, seconds(3))).rfind("refused: command_t: ", 0), 0u);
  ::close(garbage);
  const int truncated = Connect(socket_);
  const uint8_t half[] = {0, 0, 0, 40, 1, 2, 3};
  ASSERT_EQ(::send(truncated, half, sizeof(half), MSG_NOSIGNAL), 7);
  ::close(truncated);

  EXPECT_EQ(Ctl({"stop", "--socket", socket_}, &out), 0) << out;
  EXPECT_NE(out.find("ok: stop: idle"), std::string::npos) << out;
  EXPECT_EQ(Ctl({"start", "--hanging", "minus-one", "--socket", socket_}, &out), 2) << out;
  EXPECT_TRUE(plumbd.Running()) << plumbd.Log();

  // Unsigned LCM commands are not obeyed by default.
  peer.Command(command_t::START, 41);
  auto reply = peer.WaitReply("solver-s", 41);
  ASSERT_TRUE(reply) << plumbd.Log();
  EXPECT_NE(reply->message.find("refused: unsigned command over LCM"), std::string::npos);
  EXPECT_EQ(reply->state, +status_t::STATE_IDLE);

  // Without a reachable socket plumb ctl says where it looked.
  EXPECT_EQ(Ctl({"status", "--socket", dir_ + "/nothing.sock", "--timeout", "1"}, &out), 1);
  EXPECT_NE(out.find(dir_ + "/nothing.sock"), std::string::npos) << out;
  plumbd.Signal(SIGTERM);
  EXPECT_NE(plumbd.Wait(seconds(20)), -1);
  EXPECT_FALSE(std::filesystem::exists(socket_)) << "the socket file outlived the daemon";
}

TEST_F(DaemonSecurityTest, SignedLcmMessagesObeyedForgedReplayedStaleWrongKeyUnsignedRefused) {
  const auto room = MakeSimulatedRoom(30, 6, 0.2);
  Peer peer;
  ASSERT_TRUE(peer.good());
  Child plumbd;
  StartDaemon(&plumbd, daemon_test::SolverConfigYaml(
                           room.dataset.rig, "solver-k",
                           "security: {control_socket: none, key_file: " + key_ + "}\n"));
  ASSERT_TRUE(WaitReady(&peer, "solver-k", &plumbd)) << plumbd.Log();
  auto key = plumbd::LoadKeyFile(key_);
  ASSERT_TRUE(key.ok()) << key.status().ToString();
  const plumbd::HmacKey other = plumbd::MakeKey(std::vector<uint8_t>(32, 'x'));
  auto command = [](int8_t c, int64_t id) {
    command_t m;
    m.utime = plumbd::NowMicros();
    m.request_id = id;
    m.target = "";
    m.command = c;
    m.argument = "";
    return plumbd::Encode(m);
  };
  auto sign = [](const plumbd::HmacKey& k, const std::vector<uint8_t>& bytes, int64_t t) {
    auto e = plumbd::SignMessage(k, bytes, t);
    EXPECT_TRUE(e.ok());
    return e.ok() ? *e : std::vector<uint8_t>{};
  };
  const std::string channel = "PLUMB_COMMAND_SIGNED";
  auto state = [&](int64_t id) {
    auto r = peer.WaitReply("solver-k", id);
    return r ? r->state : int8_t{-1};
  };

  // A signed command (plumb ctl --key, over LCM) is obeyed.
  std::string out;
  EXPECT_EQ(Ctl({"start", "--key", key_, "--timeout", "10"}, &out), 0) << out << plumbd.Log();
  EXPECT_NE(out.find("solver-k: collecting"), std::string::npos) << out;

  // A stop, obeyed; the same envelope again later (a replay) is refused and changes nothing.
  const std::vector<uint8_t> stop = sign(*key, command(command_t::STOP, 2), plumbd::NowNanos());
  peer.PublishRaw(channel, stop);
  EXPECT_EQ(state(2), +status_t::STATE_IDLE) << plumbd.Log();
  peer.PublishRaw(channel, sign(*key, command(command_t::START, 3), plumbd::NowNanos()));
  EXPECT_EQ(state(3), +status_t::STATE_COLLECTING);
  peer.PublishRaw(channel, stop);

  // Forged (the MAC, the payload), stale (40 s old, 40 s ahead), wrong key, unsigned, garbage.
  constexpr int kForged = 3;
  for (int i = 0; i < kForged; ++i) {
    std::vector<uint8_t> forged = sign(*key, command(command_t::STOP, 10 + i), plumbd::NowNanos());
    forged[forged.size() - 1 - static_cast<size_t>(i) * 40] ^= 0x20;
    peer.PublishRaw(channel, forged);
  }
  const int64_t s40 = 40LL * 1000000000;
  peer.PublishRaw(channel, sign(*key, command(command_t::STOP, 20), plumbd::NowNanos() - s40));
  peer.PublishRaw(channel, sign(*key, command(command_t::STOP, 21), plumbd::NowNanos() + s40));
  peer.PublishRaw(channel, sign(other, command(command_t::STOP, 22), plumbd::NowNanos()));
  peer.Command(command_t::STOP, 23);
  peer.PublishRaw(channel, std::vector<uint8_t>(64, 0xa5));

  // Observations: unsigned ones refused, signed ones collected, a forged one refused.
  constexpr int kUnsignedObservations = 10;
  for (int i = 0; i < kUnsignedObservations; ++i) {
    peer.Publish("PLUMB_OBSERVATIONS", room.messages[static_cast<size_t>(i)]);
  }
  for (const bead_observation_t& m : room.messages) {
    peer.PublishRaw("PLUMB_OBSERVATIONS_SIGNED", sign(*key, plumbd::Encode(m), plumbd::NowNanos()));
    peer.WaitFor([] { return false; }, milliseconds(1));
  }
  std::vector<uint8_t> forged_obs =
      sign(*key, plumbd::Encode(room.messages.front()), plumbd::NowNanos());
  forged_obs[forged_obs.size() - 40] ^= 0x01;
  peer.PublishRaw("PLUMB_OBSERVATIONS_SIGNED", forged_obs);

  // All of it counted in status_v3_t, and none of the refused commands took effect.
  const auto expected_unsigned = 1 + kUnsignedObservations;
  ASSERT_TRUE(peer.WaitFor(
      [&] {
        auto s = peer.LastStatusV3("solver-k");
        return s && s->refused_unsigned >= expected_unsigned &&
               s->refused_bad_signature >= kForged + 1 && s->refused_malformed >= 1;
      },
      seconds(10)))
      << plumbd.Log();
  peer.Command(command_t::STATUS, 99);  // Refused too, but its reply carries the newest counts.
  peer.WaitFor([] { return false; }, milliseconds(1200));
  const status_v3_t s = *peer.LastStatusV3("solver-k");
  std::printf(
      "refused: unsigned %lld, bad signature %lld, wrong key %lld, replayed %lld, stale "
      "%lld, malformed %lld; instants collected %lld\n",
      static_cast<long long>(s.refused_unsigned), static_cast<long long>(s.refused_bad_signature),
      static_cast<long long>(s.refused_wrong_key), static_cast<long long>(s.refused_replayed),
      static_cast<long long>(s.refused_stale), static_cast<long long>(s.refused_malformed),
      static_cast<long long>(s.instants_collected));
  EXPECT_EQ(s.state, +status_t::STATE_COLLECTING) << "a refused stop took effect";
  EXPECT_EQ(s.refused_unsigned, expected_unsigned + 1);
  EXPECT_EQ(s.refused_bad_signature, kForged + 1);
  EXPECT_EQ(s.refused_replayed, 1);
  EXPECT_EQ(s.refused_stale, 2);
  EXPECT_EQ(s.refused_wrong_key, 1);
  EXPECT_EQ(s.refused_malformed, 1);
  EXPECT_EQ(s.bad_messages, 0);
  // The signed observations were collected (an instant per simulated instant at most).
  EXPECT_GT(s.instants_collected, 0);
  EXPECT_LE(s.instants_collected, 30);
  // Release-2 clients still get their status (status_v2_t) beside it.
  ASSERT_TRUE(peer.LastStatus("solver-k"));
  EXPECT_EQ(peer.LastStatus("solver-k")->instants_collected, s.instants_collected);

  // tools/plumb_client.py signs as plumb ctl does (Python's hmac, the same envelope).
  if (::access(daemon_test::PythonPath().c_str(), X_OK) == 0) {
    EXPECT_EQ(daemon_test::RunCommand(
                  {daemon_test::PythonPath(), daemon_test::SourceDir() + "/tools/plumb_client.py",
                   "--types", daemon_test::BinaryDir() + "/proto/python", "--command", "stop",
                   "--key", key_, "--timeout", "10"},
                  &out, seconds(30)),
              0)
        << out << plumbd.Log();
    EXPECT_NE(out.find("solver-k: idle"), std::string::npos) << out;
    EXPECT_NE(out.find("refused: unsigned 12, bad signature 4"), std::string::npos) << out;
  }
}

// As under the unit: RuntimeDirectory= sets $RUNTIME_DIRECTORY, and the default socket is there.
TEST_F(DaemonSecurityTest, TheDefaultSocketIsInTheRuntimeDirectory) {
  const auto room = MakeSimulatedRoom(5, 8, 0.2);
  const std::string runtime = dir_ + "/run";
  std::filesystem::create_directories(runtime);
  Peer peer;
  ASSERT_TRUE(peer.good());
  Child plumbd;
  StartDaemon(&plumbd,
              daemon_test::SolverConfigYaml(room.dataset.rig, "solver-r",
                                            "security: {allow_unsigned_commands: false}\n"),
              {{"RUNTIME_DIRECTORY", runtime}});
  ASSERT_TRUE(WaitReady(&peer, "solver-r", &plumbd)) << plumbd.Log();
  std::string out;
  EXPECT_EQ(Ctl({"status", "--socket", runtime + "/plumbd.sock"}, &out), 0) << out;
  EXPECT_NE(out.find("ok: status"), std::string::npos) << out;
  // A second daemon on the same socket refuses to start instead of taking it over.
  Child second;
  ASSERT_TRUE(second.Start(
      {daemon_test::PlumbdPath(), "--config", dir_ + "/plumbd.yaml", "--state-dir",
       dir_ + "/state2", "--set", "security.control_socket=" + runtime + "/plumbd.sock", "--set",
       "name=solver-r2"},
      dir_ + "/second.log"));
  const int st = second.Wait(seconds(20));
  EXPECT_TRUE(st != -1 && WIFEXITED(st) && WEXITSTATUS(st) == 1) << second.Log();
  EXPECT_NE(second.Log().find("another plumbd listens on it"), std::string::npos) << second.Log();
  EXPECT_EQ(Ctl({"status", "--socket", runtime + "/plumbd.sock"}, &out), 0) << out;
  EXPECT_NE(out.find("solver-r:"), std::string::npos) << out;
}

TEST_F(DaemonSecurityTest, AKeyFileReadableByOthersRefusesTheStart) {
  ASSERT_EQ(::chmod(key_.c_str(), 0644), 0);
  const auto room = MakeSimulatedRoom(5, 7, 0.2);
  std::ofstream(dir_ + "/plumbd.yaml") << daemon_test::SolverConfigYaml(
      room.dataset.rig, "solver-p", "security: {control_socket: none, key_file: " + key_ + "}\n");
  std::string out;
  EXPECT_EQ(
      daemon_test::RunCommand(
          {daemon_test::PlumbdPath(), "--config", dir_ + "/plumbd.yaml", "--check-config"}, &out),
      1);
  EXPECT_NE(out.find(key_ + " has mode 0644: group or others may read or write it; refused"),
            std::string::npos)
      << out;
  EXPECT_EQ(daemon_test::RunCommand({daemon_test::PlumbdPath(), "--config", dir_ + "/plumbd.yaml",
                                     "--state-dir", dir_ + "/state"},
                                    &out, seconds(20)),
            1);
  EXPECT_NE(out.find("mode 0644"), std::string::npos) << out;
  // plumb ctl refuses to sign with it as well.
  EXPECT_EQ(Ctl({"status", "--key", key_, "--timeout", "1"}, &out), 1);
  EXPECT_NE(out.find("mode 0644"), std::string::npos) << out;
}

}  // namespace
}  // namespace plumb
