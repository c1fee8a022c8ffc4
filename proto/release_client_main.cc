// SPDX-License-Identifier: Apache-2.0
// A subscriber of plumbd's status and calibration built the way a client of one release was:
// compiled against that release's generated headers only (proto/CMakeLists.txt makes
// release_client_<release> from proto/released/<release>/, and release_client_current, which
// reads status_v2_t). It listens for a while and prints what it could decode, one `key values`
// line each, for tests/lcm_release_clients_test.cc (release_client.py prints the same lines).
//
// Usage: release_client_X --url URL --status-channel C --calibration-channel C --source NAME
//                         [--seconds S]
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <lcm/lcm-cpp.hpp>
#include <optional>
#include <string>
#include <type_traits>
#include <utility>
#include <vector>

#include "plumb/calibration_t.hpp"
#ifdef PLUMB_CLIENT_STATUS_V2
#include "plumb/status_v2_t.hpp"
using StatusMessage = plumb::status_v2_t;
#else
#include "plumb/status_t.hpp"
using StatusMessage = plumb::status_t;
#endif

namespace {

struct Client {
  std::string source;
  int status_decoded = 0, status_undecodable = 0, status_from_source = 0;
  int calibration_decoded = 0, calibration_undecodable = 0;
  std::optional<StatusMessage> status;
  std::optional<plumb::calibration_t> calibration;

  // What lcm-gen's typed subscription does: decode() refuses (< 0) a foreign fingerprint, and
  // the message is dropped; here it is counted as well.
  void OnStatus(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    StatusMessage m;
    if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
      ++status_undecodable;
      return;
    }
    ++status_decoded;
    if (m.source != source) {
      return;
    }
    ++status_from_source;
    status = std::move(m);
  }
  void OnCalibration(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    plumb::calibration_t m;
    if (m.decode(rbuf->data, 0, static_cast<int>(rbuf->data_size)) < 0) {
      ++calibration_undecodable;
      return;
    }
    ++calibration_decoded;
    calibration = std::move(m);
  }
};

void Print(const char* key, const std::vector<std::string>& values) {
  std::printf("%s", key);
  for (const std::string& v : values) {
    std::printf(" %s", v.c_str());
  }
  std::printf("\n");
}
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
  for (const auto& v : values) {
    out.push_back(Text(v));
  }
  return out;
}

void PrintStatus(const StatusMessage& s) {
  Print("status.source", {s.source});
  Print("status.state", {Text(s.state)});
  Print("status.instants_target", {Text(s.instants_target)});
  Print("status.last_calibration_id", {Text(s.last_calibration_id)});
  Print("status.camera_ids", s.camera_ids);
  Print("status.frames", Texts(s.frames));
  Print("status.drops", Texts(s.drops));
  bool notice = false;
  for (const std::string& w : s.warnings) {
    notice |= w.rfind("deprecated", 0) == 0;
  }
  Print("status.deprecation_notice", {Text(notice ? 1 : 0)});
#ifdef PLUMB_CLIENT_STATUS_V2  // The per-camera capture health.
  Print("status.incomplete", Texts(s.incomplete));
  Print("status.frame_rate_hz", Texts(s.frame_rate_hz));
  Print("status.camera_state", Texts(s.camera_state));
#endif
}

void PrintCalibration(const plumb::calibration_t& c) {
  Print("calibration.id", {Text(c.calibration_id)});
  Print("calibration.status", {Text(c.status)});
  Print("calibration.rms_px_overall", {Text(c.rms_px_overall)});
  std::vector<std::string> ids, k, distortion, q, t;
  for (const auto& in : c.intrinsics) {
    ids.push_back(in.camera_id);
    for (double v : in.K) {
      k.push_back(Text(v));
    }
    for (double v : in.distortion) {
      distortion.push_back(Text(v));
    }
  }
  for (const auto& pose : c.poses) {
    for (double v : pose.q_cam_from_world) {
      q.push_back(Text(v));
    }
    for (double v : pose.t_cam_from_world) {
      t.push_back(Text(v));
    }
  }
  Print("calibration.camera_ids", ids);
  Print("calibration.K", k);
  Print("calibration.distortion", distortion);
  Print("calibration.q_cam_from_world", q);
  Print("calibration.t_cam_from_world", t);
}

const char* Arg(int argc, char** argv, const std::string& name, const char* fallback) {
  for (int i = 1; i + 1 < argc; ++i) {
    if (name == argv[i]) {
      return argv[i + 1];
    }
  }
  return fallback;
}

}  // namespace

int main(int argc, char** argv) {
  const char* url = Arg(argc, argv, "--url", nullptr);
  const char* status_channel = Arg(argc, argv, "--status-channel", nullptr);
  const char* calibration_channel = Arg(argc, argv, "--calibration-channel", nullptr);
  const char* source = Arg(argc, argv, "--source", nullptr);
  const double seconds = std::atof(Arg(argc, argv, "--seconds", "3"));
  if (url == nullptr || status_channel == nullptr || calibration_channel == nullptr ||
      source == nullptr || !(seconds > 0)) {
    std::fprintf(stderr,
                 "usage: %s --url URL --status-channel C --calibration-channel C --source NAME "
                 "[--seconds S]\n",
                 argv[0]);
    return 2;
  }
  lcm::LCM lcm(url);
  if (!lcm.good()) {
    std::fprintf(stderr, "%s: cannot start LCM with '%s'\n", argv[0], url);
    return 1;
  }
  Client client;
  client.source = source;
  lcm.subscribe(status_channel, &Client::OnStatus, &client)->setQueueCapacity(1000);
  lcm.subscribe(calibration_channel, &Client::OnCalibration, &client)->setQueueCapacity(1000);
  const auto end = std::chrono::steady_clock::now() +
                   std::chrono::milliseconds(static_cast<int64_t>(seconds * 1000));
  while (std::chrono::steady_clock::now() < end) {
    lcm.handleTimeout(20);
  }

  Print("status.decoded", {Text(client.status_decoded)});
  Print("status.undecodable", {Text(client.status_undecodable)});
  Print("status.from_source", {Text(client.status_from_source)});
  Print("calibration.decoded", {Text(client.calibration_decoded)});
  Print("calibration.undecodable", {Text(client.calibration_undecodable)});
  if (client.status) {
    PrintStatus(*client.status);
  }
  if (client.calibration) {
    PrintCalibration(*client.calibration);
  }
  return 0;
}
