// SPDX-License-Identifier: Apache-2.0
// Shared helpers of the daemon tests: a private network namespace with a multicast route on
// loopback, plumbd as a child process, simulated observations from the geometric simulator,
// and an LCM peer that sends commands and collects status_v2_t / calibration_t /
// calibration_v2_t.
#pragma once

#include <fcntl.h>
#include <gtest/gtest.h>
#include <net/if.h>
#include <net/route.h>
#include <netinet/in.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <lcm/lcm-cpp.hpp>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "daemon/lcm_messages.h"
#include "solver/dataset.h"
#include "solver/observation.h"
#include "solver/simulation/observation_generator.h"
#include "solver/simulation/scene.h"

namespace plumb::daemon_test {

// --- Network namespace -------------------------------------------------------------------------

inline bool WriteProcFile(const std::string& path, const std::string& text) {
  const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) return false;
  const bool ok = ::write(fd, text.data(), text.size()) == static_cast<ssize_t>(text.size());
  ::close(fd);
  return ok;
}

// Moves the calling process into a new network namespace (as root; otherwise inside a new user
// namespace where it is root), brings lo up with multicast and routes 224.0.0.0/4 to it, so that
// LCM's UDP multicast works and stays on this machine. Call it before any thread is started.
// Returns "" on success, else why it was not possible (the test then skips).
inline std::string EnterPrivateNetworkNamespace() {
  if (::unshare(CLONE_NEWNET) != 0) {
    const uid_t uid = ::geteuid();
    const gid_t gid = ::getegid();
    if (::unshare(CLONE_NEWUSER | CLONE_NEWNET) != 0) {
      return std::string("unshare(CLONE_NEWNET) not permitted: ") + std::strerror(errno);
    }
    WriteProcFile("/proc/self/setgroups", "deny");
    WriteProcFile("/proc/self/uid_map", "0 " + std::to_string(uid) + " 1");
    WriteProcFile("/proc/self/gid_map", "0 " + std::to_string(gid) + " 1");
  }
  const int s = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
  if (s < 0) return "socket failed";
  ifreq ifr{};
  std::strncpy(ifr.ifr_name, "lo", IFNAMSIZ - 1);
  if (::ioctl(s, SIOCGIFFLAGS, &ifr) != 0) return "SIOCGIFFLAGS lo failed";
  ifr.ifr_flags |= IFF_UP | IFF_MULTICAST | IFF_RUNNING;
  if (::ioctl(s, SIOCSIFFLAGS, &ifr) != 0) {
    ::close(s);
    return std::string("cannot bring lo up: ") + std::strerror(errno);
  }
  rtentry route{};
  auto* dst = reinterpret_cast<sockaddr_in*>(&route.rt_dst);
  dst->sin_family = AF_INET;
  dst->sin_addr.s_addr = htonl(0xE0000000u);  // 224.0.0.0
  auto* mask = reinterpret_cast<sockaddr_in*>(&route.rt_genmask);
  mask->sin_family = AF_INET;
  mask->sin_addr.s_addr = htonl(0xF0000000u);  // /4
  route.rt_flags = RTF_UP;
  char dev[] = "lo";
  route.rt_dev = dev;
  if (::ioctl(s, SIOCADDRT, &route) != 0 && errno != EEXIST) {
    ::close(s);
    return std::string("cannot add the multicast route: ") + std::strerror(errno);
  }
  ::close(s);
  return "";
}

// --- Paths -------------------------------------------------------------------------------------

// The build folder: $PLUMB_BINARY_DIR, else the grandparent of this test executable
// (build/tests/x_test and build/daemon/x_test both give build/).
inline std::string BinaryDir() {
  const char* b = std::getenv("PLUMB_BINARY_DIR");
  if (b != nullptr && *b != '\0') return b;
  std::error_code ec;
  const std::filesystem::path self = std::filesystem::read_symlink("/proc/self/exe", ec);
  return ec ? std::string(".") : self.parent_path().parent_path().string();
}
// The source folder: $PLUMB_SOURCE_DIR, else the one CMake recorded for the build folder.
inline std::string SourceDir() {
  const char* s = std::getenv("PLUMB_SOURCE_DIR");
  if (s != nullptr && *s != '\0') return s;
  std::ifstream cache(BinaryDir() + "/CMakeCache.txt");
  const std::string key = "plumb_SOURCE_DIR:STATIC=";
  for (std::string line; std::getline(cache, line);) {
    if (line.rfind(key, 0) == 0) return line.substr(key.size());
  }
  return ".";
}
inline std::string PlumbdPath() { return BinaryDir() + "/daemon/plumbd"; }
inline std::string PlumbPath() { return BinaryDir() + "/tools/plumb"; }
// The Python of the LCM clients: $PLUMB_PYTHON, else the build's PLUMB_PYTHON, else the .venv.
inline std::string PythonPath() {
  const char* p = std::getenv("PLUMB_PYTHON");
  if (p != nullptr && *p != '\0') return p;
  std::ifstream cache(BinaryDir() + "/CMakeCache.txt");
  const std::string key = "PLUMB_PYTHON:FILEPATH=";
  for (std::string line; std::getline(cache, line);) {
    if (line.rfind(key, 0) == 0) return line.substr(key.size());
  }
  return SourceDir() + "/.venv/bin/python";
}

inline std::string FreshDir(const std::string& name) {
  std::string d = ::testing::TempDir() + "/" + name + "_" + std::to_string(::getpid());
  std::filesystem::remove_all(d);
  std::filesystem::create_directories(d);
  return d;
}

inline std::string ReadFile(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

// --- Child processes ---------------------------------------------------------------------------

// A child process with stdout+stderr in a file; killed (SIGKILL) if still running at the end.
class Child {
 public:
  Child() = default;
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  ~Child() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      int st;
      ::waitpid(pid_, &st, 0);
    }
  }

  bool Start(const std::vector<std::string>& argv, const std::string& log_path,
             const std::map<std::string, std::string>& env = {}) {
    log_path_ = log_path;
    pid_ = ::fork();
    if (pid_ < 0) return false;
    if (pid_ == 0) {
      const int fd = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (fd >= 0) {
        ::dup2(fd, 1);
        ::dup2(fd, 2);
      }
      for (const auto& [k, v] : env) ::setenv(k.c_str(), v.c_str(), 1);
      std::vector<char*> args;
      args.reserve(argv.size() + 1);
      for (const auto& a : argv) args.push_back(const_cast<char*>(a.c_str()));
      args.push_back(nullptr);
      ::execv(args[0], args.data());
      std::fprintf(stderr, "exec %s: %s\n", args[0], std::strerror(errno));
      ::_exit(127);
    }
    return true;
  }
  pid_t pid() const { return pid_; }
  bool Running() {
    if (pid_ <= 0) return false;
    int st;
    const pid_t r = ::waitpid(pid_, &st, WNOHANG);
    if (r == pid_) {
      pid_ = -1;
      status_ = st;
      return false;
    }
    return true;
  }
  void Signal(int sig) {
    if (pid_ > 0) ::kill(pid_, sig);
  }
  // Waits for the exit; returns the wait status, or -1 on timeout.
  int Wait(std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (std::chrono::steady_clock::now() < end) {
      if (!Running()) return status_;
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    return -1;
  }
  std::string Log() const { return ReadFile(log_path_); }

 private:
  pid_t pid_ = -1;
  int status_ = 0;
  std::string log_path_;
};

// Runs a command to completion, returning its exit code and output.
inline int RunCommand(const std::vector<std::string>& argv, std::string* output,
                      std::chrono::seconds timeout = std::chrono::seconds(120)) {
  const std::string log = ::testing::TempDir() + "/cmd_" + std::to_string(::getpid()) + ".log";
  Child c;
  if (!c.Start(argv, log)) return -1;
  const int st = c.Wait(timeout);
  if (output) *output = c.Log();
  if (st < 0) return -1;
  return WIFEXITED(st) ? WEXITSTATUS(st) : 128 + WTERMSIG(st);
}

// --- Simulated observations --------------------------------------------------------------------

struct SimulatedRoom {
  sim::SimulatedScene scene;
  Dataset dataset;                           // What a perfect tracker would report (noisy).
  std::vector<bead_observation_t> messages;  // One per (camera, instant), in time order.
};

// An 8-camera room (the simulator's default ring) with `num_instants` instants of a swinging
// string (`instant_rate_hz` of them per second), observed with `noise_px` pixel noise, as the
// messages a capture host would publish.
inline SimulatedRoom MakeSimulatedRoom(int num_instants, uint64_t seed, double noise_px,
                                       int num_cameras = 8, double instant_rate_hz = 10.0) {
  SimulatedRoom r;
  sim::SceneOptions options;
  options.seed = seed;
  options.room.num_cameras = num_cameras;
  options.instant_rate_hz = instant_rate_hz;
  options.SetNumInstantsPerHanging(num_instants);
  auto scene = sim::SimulateScene(options);
  if (!scene.ok()) {
    ADD_FAILURE() << scene.status().ToString();
    return r;
  }
  r.scene = std::move(*scene);
  sim::ObservationOptions obs;
  obs.noise_sigma_px = noise_px;
  obs.seed = seed + 1;
  auto made = sim::MakeObservations(r.scene, obs);
  if (!made.ok()) {
    ADD_FAILURE() << made.status().ToString();
    return r;
  }
  r.dataset = made->dataset;
  std::map<std::pair<int64_t, int>, BeadObservation> groups;  // (instant, camera)
  std::map<std::pair<int64_t, int>, int> hanging;
  for (const BeadPoint& p : r.dataset.points) {
    BeadObservation& o = groups[{p.instant.value(), p.camera.value()}];
    o.camera_id = r.dataset.rig.cameras[static_cast<size_t>(p.camera.value())].id;
    o.timestamp_ns = p.time_ns;
    o.frame_sequence = static_cast<uint64_t>(p.instant.value());
    DetectedBead b;
    b.bead = p.bead;
    b.uv = p.uv;
    b.sigma_px = noise_px;
    b.quality = 1.0f;
    o.beads.push_back(b);
    hanging[{p.instant.value(), p.camera.value()}] = p.hanging.value();
  }
  std::vector<std::pair<int64_t, bead_observation_t>> timed;
  timed.reserve(groups.size());
  for (const auto& [key, o] : groups) {
    timed.emplace_back(o.timestamp_ns, plumbd::ToLcm(o, "test-capture", hanging[key], 1));
  }
  std::stable_sort(timed.begin(), timed.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (auto& t : timed) r.messages.push_back(std::move(t.second));
  return r;
}

// The security section of the tests' configs unless they give their own: no control socket (the
// default path is shared by every daemon of the host) and, as on a closed network, unsigned LCM
// commands and observations accepted (the tests that exercise the authentication give theirs).
constexpr char kClosedNetworkSecurity[] =
    "security:\n  control_socket: none\n  allow_unsigned_commands: true\n"
    "  allow_unsigned_observations: true\n";

// Writes a solver-role config for the simulated room's rig (`extra` appended; with
// kClosedNetworkSecurity unless `extra` has a security section).
inline std::string SolverConfigYaml(const Rig& rig, const std::string& name,
                                    const std::string& extra = "") {
  std::string y =
      "name: " + name + "\nrole: solver\nlog_level: info\nstring:\n  bead_distances_m: [";
  for (size_t i = 0; i < rig.string.bead_distances_m.size(); ++i) {
    y += (i ? ", " : "") + std::to_string(rig.string.bead_distances_m[i]);
  }
  y += "]\ncameras:\n";
  for (const CameraInfo& c : rig.cameras) {
    y += "  - {id: " + c.id + ", image_size: [" + std::to_string(c.width) + ", " +
         std::to_string(c.height) + "]}\n";
  }
  const bool own_security =
      extra.rfind("security:", 0) == 0 || extra.find("\nsecurity:") != std::string::npos;
  return y + extra + (own_security ? "" : kClosedNetworkSecurity);
}

// --- An LCM peer -------------------------------------------------------------------------------

class Peer {
 public:
  explicit Peer(const std::string& url = "udpm://239.255.76.67:7667?ttl=0&recv_buf_size=4194304")
      : lcm_(url) {
    if (!lcm_.good()) return;
    lcm_.subscribe("PLUMB_STATUS_V2", &Peer::OnStatus, this)->setQueueCapacity(10000);
    lcm_.subscribe("PLUMB_CALIBRATION", &Peer::OnCalibration, this)->setQueueCapacity(10000);
    lcm_.subscribe("PLUMB_CALIBRATION_V2", &Peer::OnCalibrationV2, this)->setQueueCapacity(10000);
    lcm_.subscribe("PLUMB_STATUS_V3", &Peer::OnStatusV3, this)->setQueueCapacity(10000);
  }
  bool good() { return lcm_.good(); }
  lcm::LCM& lcm() { return lcm_; }

  void PublishRaw(const std::string& channel, const std::vector<uint8_t>& bytes) {
    lcm_.publish(channel, bytes.data(), static_cast<unsigned>(bytes.size()));
  }
  template <typename M>
  void Publish(const std::string& channel, const M& m) {
    PublishRaw(channel, plumbd::Encode(m));
  }
  void Command(int8_t command, int64_t request_id, const std::string& argument = "",
               const std::string& target = "") {
    command_t c;
    c.utime = plumbd::NowMicros();
    c.request_id = request_id;
    c.target = target;
    c.command = command;
    c.argument = argument;
    Publish("PLUMB_COMMAND", c);
  }

  // Handles messages for `timeout` or until `done` holds.
  bool WaitFor(const std::function<bool()>& done, std::chrono::milliseconds timeout) {
    const auto end = std::chrono::steady_clock::now() + timeout;
    while (!done()) {
      if (std::chrono::steady_clock::now() >= end) return false;
      lcm_.handleTimeout(20);
    }
    return true;
  }
  // The newest status from `source`.
  std::optional<status_v2_t> LastStatus(const std::string& source) const {
    auto it = statuses_.find(source);
    if (it == statuses_.end()) return std::nullopt;
    return it->second;
  }
  // Waits for a status of `source` that mentions "request <id>:".
  std::optional<status_v2_t> WaitReply(
      const std::string& source, int64_t request_id,
      std::chrono::milliseconds timeout = std::chrono::seconds(5)) {
    const std::string tag = "request " + std::to_string(request_id) + ":";
    std::optional<status_v2_t> reply;
    WaitFor(
        [&] {
          for (const status_v2_t& s : history_) {
            if (s.source == source && s.message.find(tag) != std::string::npos) {
              reply = s;
              return true;
            }
          }
          return false;
        },
        timeout);
    return reply;
  }
  // The newest status_v3_t from `source` (with the counts of refused messages).
  std::optional<status_v3_t> LastStatusV3(const std::string& source) const {
    auto it = statuses_v3_.find(source);
    if (it == statuses_v3_.end()) return std::nullopt;
    return it->second;
  }
  const std::vector<calibration_t>& calibrations() const { return calibrations_; }
  const std::vector<calibration_v2_t>& calibrations_v2() const { return calibrations_v2_; }
  int64_t status_count() const { return static_cast<int64_t>(history_.size()); }

 private:
  void OnStatus(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    auto s = plumbd::DecodeStatusV2(rbuf->data, static_cast<int>(rbuf->data_size));
    if (!s.ok()) return;
    statuses_[s->source] = *s;
    history_.push_back(*s);
  }
  void OnStatusV3(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    auto s = plumbd::DecodeStatusV3(rbuf->data, static_cast<int>(rbuf->data_size));
    if (s.ok()) statuses_v3_[s->source] = *s;
  }
  void OnCalibration(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    auto c = plumbd::DecodeCalibration(rbuf->data, static_cast<int>(rbuf->data_size));
    if (c.ok()) calibrations_.push_back(*c);
  }
  void OnCalibrationV2(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    auto c = plumbd::DecodeCalibrationV2(rbuf->data, static_cast<int>(rbuf->data_size));
    if (c.ok()) calibrations_v2_.push_back(*c);
  }

  lcm::LCM lcm_;
  std::map<std::string, status_v2_t> statuses_;
  std::map<std::string, status_v3_t> statuses_v3_;
  std::vector<status_v2_t> history_;
  std::vector<calibration_t> calibrations_;
  std::vector<calibration_v2_t> calibrations_v2_;
};

// --- The fixture -------------------------------------------------------------------------------

// The base of the daemon integration tests: SetUp() enters a private network namespace, checks
// that plumbd (and plumb, when the test needs it) is built, skipping with the reason otherwise,
// and makes a fresh folder for the test (dir_); StartPlumbd() runs plumbd on a config written
// there, its state in state_. A derived SetUp() calls this one first and returns when
// IsSkipped().
class DaemonTest : public ::testing::Test {
 protected:
  explicit DaemonTest(bool needs_plumb = false) : needs_plumb_(needs_plumb) {}

  void SetUp() override {
    const std::string why = EnterPrivateNetworkNamespace();
    if (!why.empty()) GTEST_SKIP() << "no private network namespace: " << why;
    std::vector<std::string> binaries = {PlumbdPath()};
    if (needs_plumb_) binaries.push_back(PlumbPath());
    for (const std::string& p : binaries) {
      if (::access(p.c_str(), X_OK) != 0) GTEST_SKIP() << p << " is not built";
    }
    dir_ = FreshDir(::testing::UnitTest::GetInstance()->current_test_info()->name());
    state_ = dir_ + "/state";
  }

  // Writes `yaml` to dir_/plumbd.yaml and starts plumbd on it (--state-dir state_), its output
  // in dir_/`log_name`. False when it could not be started.
  bool StartPlumbd(Child* child, const std::string& yaml,
                   const std::map<std::string, std::string>& env = {},
                   const std::string& log_name = "plumbd.log") {
    const std::string config = dir_ + "/plumbd.yaml";
    std::ofstream(config) << yaml;
    return child->Start({PlumbdPath(), "--config", config, "--state-dir", state_},
                        dir_ + "/" + log_name, env);
  }

  std::string dir_, state_;

 private:
  bool needs_plumb_ = false;
};

}  // namespace plumb::daemon_test
