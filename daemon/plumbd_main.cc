// SPDX-License-Identifier: Apache-2.0
// plumbd: the plumb calibration daemon (systemd service). Reads its configuration, then runs the
// state machine of daemon/daemon.h until SIGTERM.
#include <unistd.h>

#include <cstdio>
#include <cstring>
#include <string>
#include <vector>

#include "daemon/config.h"
#include "daemon/daemon.h"
#include "daemon/signed_message.h"
#include "solver/logging.h"

namespace {

constexpr char kLogCategory[] = "daemon";

constexpr const char* kDefaultConfigPath = "/etc/plumb/plumbd.yaml";

void Usage(FILE* out) {
  std::fprintf(out,
               "usage: plumbd [--config FILE|default] [--set key.path=value ...]\n"
               "              [--state-dir DIR] [--log-level debug|info|warning|error]\n"
               "              [--check-config] [--print-default-config]\n\n"
               "  --config FILE           configuration (default %s; when that file does not\n"
               "                          exist, or with 'default': the embedded default, a\n"
               "                          simulated room of 8 cameras)\n"
               "  --set key.path=value    override one key (YAML value), e.g.\n"
               "                          --set collection.instants_per_camera=500\n"
               "  --state-dir DIR         state directory (observations, calibrations)\n"
               "  --check-config          validate the configuration, print it, exit\n"
               "  --print-default-config  print the embedded default configuration\n\n"
               "Signals: SIGTERM/SIGINT stop cleanly, SIGHUP reloads the configuration.\n",
               kDefaultConfigPath);
}

}  // namespace

int main(int argc, char** argv) {
  using namespace plumb::plumbd;
  std::string config_path;
  bool config_given = false;
  std::vector<ConfigOverride> overrides;
  std::string state_dir;
  std::string log_level;
  bool check_only = false;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](const char* name) -> const char* {
      const std::string prefix = std::string(name) + "=";
      if (a.rfind(prefix, 0) == 0) return argv[i] + prefix.size();
      if (a == name && i + 1 < argc) return argv[++i];
      std::fprintf(stderr, "plumbd: %s needs a value\n", name);
      std::exit(2);
    };
    if (a == "--help" || a == "-h") {
      Usage(stdout);
      return 0;
    } else if (a == "--print-default-config") {
      std::fputs(EmbeddedDefaultConfigText().c_str(), stdout);
      return 0;
    } else if (a == "--check-config") {
      check_only = true;
    } else if (a.rfind("--config", 0) == 0) {
      config_path = value("--config");
      config_given = true;
    } else if (a.rfind("--set", 0) == 0) {
      auto o = ParseConfigOverride(value("--set"));
      if (!o.ok()) {
        std::fprintf(stderr, "plumbd: %s\n", o.status().message().c_str());
        return 2;
      }
      overrides.push_back(*o);
    } else if (a.rfind("--state-dir", 0) == 0) {
      state_dir = value("--state-dir");
    } else if (a.rfind("--log-level", 0) == 0) {
      log_level = value("--log-level");
    } else {
      std::fprintf(stderr, "plumbd: unknown argument '%s'\n\n", a.c_str());
      Usage(stderr);
      return 2;
    }
  }
  plumb::SetLogLevel(plumb::LogLevel::kInfo);
  if (!config_given) {
    if (::access(kDefaultConfigPath, F_OK) == 0) {
      config_path = kDefaultConfigPath;
    } else {
      config_path = "default";
      PLUMB_LOG(kInfo, kLogCategory)
          << "no " << kDefaultConfigPath << ": running the embedded default configuration";
    }
  }
  if (!log_level.empty()) overrides.push_back({"log_level", log_level});
  auto config = LoadConfig(config_path, overrides);
  if (!config.ok()) {
    std::fprintf(stderr, "plumbd: %s\n", config.status().message().c_str());
    return 1;
  }
  if (!state_dir.empty()) config->state_directory = state_dir;
  if (check_only) {
    // The key file as the start would read it (a key readable by others refuses the start).
    std::string key = "none";
    if (!config->security.key_file.empty()) {
      auto loaded = LoadKeyFile(config->security.key_file);
      if (!loaded.ok()) {
        std::fprintf(stderr, "plumbd: %s: security.key_file: %s\n", config->source.c_str(),
                     loaded.status().message().c_str());
        return 1;
      }
      key = loaded->id;
    }
    const std::string socket = ControlSocketPath(config->security);
    std::printf(
        "%s: ok\n  name %s, role %s, %zu camera entries, %d beads, state %s\n  lcm %s\n"
        "  control socket %s, key %s, unsigned LCM commands %s, unsigned observations %s\n",
        config->source.c_str(), config->name.c_str(), RoleName(config->role),
        config->cameras.size(), config->string.NumBeads(), config->state_directory.c_str(),
        config->lcm.url.c_str(), socket.empty() ? "none" : socket.c_str(), key.c_str(),
        config->security.allow_unsigned_commands ? "obeyed" : "refused",
        config->security.allow_unsigned_observations ? "accepted" : "refused");
    return 0;
  }
  DaemonOptions options;
  options.config_path = config_path;
  options.overrides = overrides;
  options.state_directory = state_dir;
  Daemon daemon(*config, options);
  const plumb::Status status = daemon.Run();
  if (!status.ok()) {
    std::fprintf(stderr, "plumbd: %s\n", status.message().c_str());
    return 1;
  }
  return 0;
}
