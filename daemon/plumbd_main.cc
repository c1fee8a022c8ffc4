// SPDX-License-Identifier: Apache-2.0
// plumbd: the plumb calibration daemon (systemd service). Reads its configuration, then runs the
// state machine of daemon/daemon.h until SIGTERM.
#include <unistd.h>

#include <CLI/CLI.hpp>
#include <cstdio>
#include <exception>
#include <memory>
#include <string>
#include <vector>

#include "daemon/config.h"
#include "daemon/daemon.h"
#include "daemon/signed_message.h"
#include "solver/logging.h"

namespace {

constexpr char kLogCategory[] = "daemon";

constexpr const char* kDefaultConfigPath = "/etc/plumb/plumbd.yaml";

// plumbd's own help layout: CLI11's, with the synopsis of the description instead of the generic
// "Usage:" line (as `plumb`'s commands, tools/cli.cc).
class HelpFormatter : public CLI::Formatter {
 public:
  std::string make_usage(const CLI::App*, std::string) const override { return ""; }
};

std::string Description() {
  return std::string(
             "plumbd [--config FILE|default] [--set key.path=value ...] [options]\n\n"
             "The plumb calibration daemon. Its configuration: --config FILE, default\n") +
         kDefaultConfigPath +
         "; when that file does not exist, or with 'default', the embedded\n"
         "default (a simulated room of 8 cameras).";
}

int RunPlumbd(int argc, char** argv) {
  using namespace plumb::plumbd;
  std::string config_path;
  std::vector<std::string> sets;
  std::string state_dir;
  std::string log_level;
  bool check_only = false;
  bool print_default = false;
  CLI::App app(Description(), "plumbd");
  app.formatter(std::make_shared<HelpFormatter>());
  app.get_formatter()->column_width(30);
  app.footer("Signals: SIGTERM/SIGINT stop cleanly, SIGHUP reloads the configuration.");
  CLI::Option* config_flag =
      app.add_option("--config", config_path, "configuration file, or 'default'");
  app.add_option("--set", sets,
                 "override one key (YAML value), e.g. --set collection.instants_per_camera=500")
      ->allow_extra_args(false);
  app.add_option("--state-dir", state_dir, "state directory (observations, calibrations)");
  app.add_option("--log-level", log_level, "debug, info, warning or error")
      ->check(CLI::IsMember({"debug", "info", "warning", "error"}));
  app.add_flag("--check-config", check_only, "validate the configuration, print it, exit");
  app.add_flag("--print-default-config", print_default, "print the embedded default configuration");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    return 0;
  } catch (const CLI::ParseError& e) {
    std::fprintf(stderr, "plumbd: %s (see plumbd --help)\n", e.what());
    return 2;
  }
  if (print_default) {
    std::fputs(EmbeddedDefaultConfigText().c_str(), stdout);
    return 0;
  }
  std::vector<ConfigOverride> overrides;
  for (const std::string& set : sets) {
    auto o = ParseConfigOverride(set);
    if (!o.ok()) {
      std::fprintf(stderr, "plumbd: %s\n", o.status().message().c_str());
      return 2;
    }
    overrides.push_back(*o);
  }
  const bool config_given = config_flag->count() > 0;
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

}  // namespace

// An exception that escapes (out of memory, a library's) ends plumbd with its message and
// status 1, not with std::terminate; systemd restarts it either way.
int main(int argc, char** argv) {
  try {
    return RunPlumbd(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "plumbd: fatal: %s\n", e.what());
  } catch (...) {
    std::fprintf(stderr, "plumbd: fatal: an unknown exception\n");
  }
  return 1;
}
