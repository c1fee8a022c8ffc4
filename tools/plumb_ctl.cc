// SPDX-License-Identifier: Apache-2.0
// `plumb ctl start|stop|solve|reset|status`: sends a command_t to plumbd over its control socket
// (or, with --key, signed over LCM) and prints the status_v3_t that answers it (and, with
// `solve --wait`, the calibration_t that follows).
#include <poll.h>

#include <chrono>
#include <cstdio>
#include <lcm/lcm-cpp.hpp>
#include <optional>
#include <random>
#include <string>
#include <vector>

#include "daemon/config.h"
#include "daemon/control_socket.h"
#include "daemon/lcm_messages.h"
#include "daemon/signed_message.h"
#include "tools/cli.h"

namespace {

using plumb::plumbd::CommandName;
using plumb::plumbd::StateName;
using Clock = std::chrono::steady_clock;

void PrintStatus(const plumb::status_v3_t& s) {
  std::printf("%s: %s (%s)\n", s.source.c_str(), StateName(s.state), s.message.c_str());
  std::printf(
      "  instants %lld / target %lld per camera, progress %.0f%%, last calibration %lld,"
      " bad messages %lld\n",
      static_cast<long long>(s.instants_collected), static_cast<long long>(s.instants_target),
      100.0 * s.progress, static_cast<long long>(s.last_calibration_id),
      static_cast<long long>(s.bad_messages));
  if (s.num_cameras > 0) {
    static constexpr const char* kCameraState[] = {"?", "running", "FAILED", "ended"};
    std::printf("  %-16s %10s %8s %10s %7s %8s %10s %9s\n", "camera", "frames", "drops",
                "incomplete", "fps", "state", "instants", "coverage");
    for (int i = 0; i < s.num_cameras; ++i) {
      const size_t k = static_cast<size_t>(i);
      const int state = static_cast<unsigned char>(s.camera_state[k]);
      std::printf("  %-16s %10lld %8lld %10lld %7.1f %8s %10lld %8.0f%%\n", s.camera_ids[k].c_str(),
                  static_cast<long long>(s.frames[k]), static_cast<long long>(s.drops[k]),
                  static_cast<long long>(s.incomplete[k]), s.frame_rate_hz[k],
                  state >= 0 && state <= 3 ? kCameraState[state] : "?",
                  static_cast<long long>(s.observations[k]), 100.0 * s.coverage[k]);
    }
  }
  std::printf(
      "  refused over LCM: unsigned %lld, bad signature %lld, wrong key %lld, replayed %lld, "
      "stale %lld, malformed %lld; control socket commands %lld\n",
      static_cast<long long>(s.refused_unsigned), static_cast<long long>(s.refused_bad_signature),
      static_cast<long long>(s.refused_wrong_key), static_cast<long long>(s.refused_replayed),
      static_cast<long long>(s.refused_stale), static_cast<long long>(s.refused_malformed),
      static_cast<long long>(s.control_commands));
  for (const std::string& w : s.warnings) std::printf("  warning: %s\n", w.c_str());
}

void PrintCalibration(const plumb::calibration_t& c) {
  static constexpr const char* kStatus[] = {"ok", "warnings", "FAILED"};
  std::printf("calibration %lld: %s, %d cameras, %d instants, rms %.3f px, bead spacing %.3f%%\n",
              static_cast<long long>(c.calibration_id),
              c.status >= 0 && c.status <= 2 ? kStatus[c.status] : "?", c.num_cameras,
              c.num_instants, c.rms_px_overall, c.bead_spacing_error_pct);
  for (int i = 0; i < c.num_cameras; ++i) {
    const auto& in = c.intrinsics[static_cast<size_t>(i)];
    const auto& p = c.poses[static_cast<size_t>(i)];
    std::printf("  %-12s fx %.2f fy %.2f cx %.2f cy %.2f  t [%.4f %.4f %.4f] m  rms %.3f px\n",
                in.camera_id.c_str(), in.K[0], in.K[4], in.K[2], in.K[5], p.t_cam_from_world[0],
                p.t_cam_from_world[1], p.t_cam_from_world[2], c.rms_px[static_cast<size_t>(i)]);
  }
  for (const std::string& w : c.warnings) std::printf("  warning: %s\n", w.c_str());
}

struct Listener {
  int64_t request_id = 0;
  std::string target;
  std::optional<plumb::status_v3_t> reply;
  std::optional<plumb::calibration_t> calibration;
  int64_t min_calibration_id = -1;

  void OnStatus(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    auto s = plumb::plumbd::DecodeStatusV3(rbuf->data, static_cast<int>(rbuf->data_size));
    if (!s.ok()) return;
    if (!target.empty() && s->source != target) return;
    const std::string tag = "request " + std::to_string(request_id) + ":";
    if (s->message.find(tag) == std::string::npos) return;
    if (!reply) reply = *s;
  }
  void OnCalibration(const lcm::ReceiveBuffer* rbuf, const std::string&) {
    auto c = plumb::plumbd::DecodeCalibration(rbuf->data, static_cast<int>(rbuf->data_size));
    if (c.ok() && c->calibration_id > min_calibration_id) calibration = *c;
  }
};

// Sends `m` signed with `key_file`'s key on the signed command channel, resending (with a fresh
// nonce) every 0.5 s until a status answers it or `timeout_s` passes.
int SendSignedOverLcm(lcm::LCM* lcm, const plumb::plumbd::LcmConfig& lcm_config,
                      const std::string& key_file, const plumb::command_t& m, double timeout_s,
                      Listener* listener) {
  auto key = plumb::plumbd::LoadKeyFile(key_file);
  if (!key.ok()) {
    std::fprintf(stderr, "plumb ctl: %s\n", key.status().message().c_str());
    return 1;
  }
  const auto bytes = plumb::plumbd::Encode(m);
  const std::string channel = plumb::plumbd::SignedChannel(lcm_config.command_channel);
  const auto deadline =
      Clock::now() + std::chrono::milliseconds(static_cast<int>(timeout_s * 1000));
  auto next_send = Clock::now();
  while (!listener->reply && Clock::now() < deadline) {
    if (Clock::now() >= next_send) {
      auto envelope = plumb::plumbd::SignMessage(*key, bytes, plumb::plumbd::NowNanos());
      if (!envelope.ok()) {
        std::fprintf(stderr, "plumb ctl: %s\n", envelope.status().message().c_str());
        return 1;
      }
      lcm->publish(channel, envelope->data(), static_cast<unsigned>(envelope->size()));
      next_send = Clock::now() + std::chrono::milliseconds(500);
    }
    lcm->handleTimeout(50);
  }
  if (!listener->reply) {
    std::fprintf(stderr,
                 "plumb ctl: no answer within %.1f s on %s (is plumbd running there, "
                 "with the same key?)\n",
                 timeout_s, lcm_config.url.c_str());
    return 1;
  }
  return 0;
}

// Sends `m` over the control socket; the reply's status goes to `listener->reply`.
int SendOverSocket(const std::string& path, const plumb::command_t& m, double timeout_s,
                   Listener* listener, bool* refused) {
  auto reply = plumb::plumbd::SendControlRequest(
      path, plumb::plumbd::Encode(m),
      std::chrono::milliseconds(static_cast<int64_t>(timeout_s * 1000)));
  if (!reply.ok()) {
    std::fprintf(stderr,
                 "plumb ctl: %s (is plumbd running? as a member of its group? "
                 "--socket PATH, or --key FILE to command over LCM)\n",
                 reply.status().message().c_str());
    return 1;
  }
  *refused = reply->line.rfind("ok:", 0) != 0;
  std::printf("%s\n", reply->line.c_str());
  if (!reply->payload.empty()) {
    auto s = plumb::plumbd::DecodeStatusV3(reply->payload.data(),
                                           static_cast<int>(reply->payload.size()));
    if (s.ok()) listener->reply = *s;
  }
  return 0;
}

int RunCtl(const std::vector<std::string>& args) {
  plumb::cli::Parser parser(
      "ctl",
      "plumb ctl start|stop|solve|reset|status [flags]\n\n"
      "Sends the command to plumbd over its control socket (default: the config's\n"
      "security.control_socket, else $RUNTIME_DIRECTORY/plumbd.sock or /run/plumb/plumbd.sock)\n"
      "and prints the status that answers it; with --key, signed over LCM instead.");
  std::string name;
  std::string config_path;
  std::string lcm_url;
  std::string target;
  long hanging = -1;
  double timeout_s = 5.0;
  std::string socket;
  std::string key;
  bool wait_flag = false;
  CLI::App& app = parser.app();
  app.add_option("command", name, "start, stop, solve, reset or status")->required();
  app.add_option("--target", target, "the plumbd (its config's name) that obeys; all when empty");
  app.add_option("--hanging", hanging, "start: the hanging index (-1: the daemon's next)");
  app.add_flag("--wait", wait_flag, "solve: also wait for the calibration (over LCM), print it");
  app.add_option("--timeout", timeout_s, "seconds to wait for the answer");
  app.add_option("--config", config_path,
                 "take the socket, LCM URL and channel names from this plumbd config");
  CLI::Option* socket_flag = app.add_option("--socket", socket, "the control socket's path");
  app.add_option("--key", key, "sign the command with this key file and send it over LCM")
      ->excludes(socket_flag);
  app.add_option("--lcm-url", lcm_url, "LCM URL (default: the config's, else LCM's default)");
  if (std::optional<int> code = parser.Parse(args)) return *code;
  const int8_t command = plumb::plumbd::ParseCommandName(name);
  if (command < 0) {
    std::fprintf(stderr, "plumb ctl: unknown command '%s' (start, stop, solve, reset, status)\n",
                 name.c_str());
    return 2;
  }
  plumb::plumbd::LcmConfig lcm_config;
  plumb::plumbd::SecurityConfig security;
  if (!config_path.empty()) {
    auto config = plumb::plumbd::LoadConfig(config_path);
    if (!config.ok()) {
      std::fprintf(stderr, "plumb ctl: %s\n", config.status().message().c_str());
      return 1;
    }
    lcm_config = config->lcm;
    security = config->security;
  }
  if (!lcm_url.empty()) lcm_config.url = lcm_url;
  const bool over_lcm = !key.empty();
  const bool wait = command == plumb::command_t::SOLVE && wait_flag;

  // LCM: the channel of a signed command and its answer, and the calibration of --wait
  // (subscribed before the command goes out, so that it cannot be missed).
  std::optional<lcm::LCM> lcm;
  Listener listener;
  listener.request_id = static_cast<int64_t>(std::random_device{}() & 0x7fffffff) + 1;
  listener.target = target;
  if (over_lcm || wait) {
    lcm.emplace(lcm_config.url);
    if (!lcm->good()) {
      std::fprintf(stderr, "plumb ctl: cannot start LCM with '%s' (is there a multicast route?)\n",
                   lcm_config.url.c_str());
      return 1;
    }
    lcm->subscribe(plumb::plumbd::VersionedChannel(lcm_config.status_channel, 3),
                   &Listener::OnStatus, &listener)
        ->setQueueCapacity(1000);
    lcm->subscribe(lcm_config.calibration_channel, &Listener::OnCalibration, &listener)
        ->setQueueCapacity(1000);
  }

  plumb::command_t m;
  m.utime = plumb::plumbd::NowMicros();
  m.request_id = listener.request_id;
  m.target = listener.target;
  m.command = command;
  m.argument = (command == plumb::command_t::START && hanging >= 0) ? std::to_string(hanging) : "";

  bool refused = false;
  if (over_lcm) {
    const int code = SendSignedOverLcm(&*lcm, lcm_config, key, m, timeout_s, &listener);
    if (code != 0) return code;
    refused = listener.reply->message.find("refused") != std::string::npos;
  } else {
    const std::string path = !socket.empty() ? socket : plumb::plumbd::ControlSocketPath(security);
    if (path.empty()) {
      std::fprintf(stderr, "plumb ctl: the config has no control socket (none): use --key\n");
      return 2;
    }
    const int code = SendOverSocket(path, m, timeout_s, &listener, &refused);
    if (code != 0) return code;
  }
  if (listener.reply) PrintStatus(*listener.reply);
  if (wait && !refused && listener.reply) {
    listener.min_calibration_id = listener.reply->last_calibration_id;
    const auto wait_deadline =
        Clock::now() +
        std::chrono::milliseconds(static_cast<int>(std::max(timeout_s, 600.0) * 1000));
    while (!listener.calibration && Clock::now() < wait_deadline) lcm->handleTimeout(100);
    if (!listener.calibration) {
      std::fprintf(stderr, "plumb ctl: no calibration arrived\n");
      return 1;
    }
    PrintCalibration(*listener.calibration);
    return listener.calibration->status == plumb::calibration_t::STATUS_FAILED ? 1 : 0;
  }
  return refused ? 1 : 0;
}

}  // namespace

PLUMB_CLI_COMMAND("ctl", "control a running plumbd: start, stop, solve, reset, status", RunCtl);
