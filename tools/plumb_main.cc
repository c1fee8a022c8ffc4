// SPDX-License-Identifier: Apache-2.0
// `plumb`: the offline command line (simulate, track, solve, export, ctl, ...). Each subcommand
// lives in its own plumb_<name>.cc and registers itself with PLUMB_CLI_COMMAND.
#include <cstdio>
#include <string>
#include <vector>

#include "solver/logging.h"
#include "tools/cli.h"

namespace {

void PrintUsage() {
  std::printf(
      "usage: plumb [--log-level debug|info|warning|error] <command> [flags]\n\ncommands:\n");
  for (const auto& [name, cmd] : plumb::cli::Commands()) {
    std::printf("  %-10s %s\n", name.c_str(), cmd.summary.c_str());
  }
  std::printf("\n`plumb <command> --help` describes a command's flags.\n");
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> args(argv + 1, argv + argc);
  plumb::SetLogLevel(plumb::LogLevel::kWarning);
  while (!args.empty() && args[0].rfind("--log-level", 0) == 0) {
    std::string value;
    if (args[0] == "--log-level" && args.size() >= 2) {
      value = args[1];
      args.erase(args.begin(), args.begin() + 2);
    } else if (args[0].rfind("--log-level=", 0) == 0) {
      value = args[0].substr(12);
      args.erase(args.begin());
    } else {
      std::fprintf(stderr, "plumb: --log-level needs a value\n");
      return 2;
    }
    plumb::LogLevel level;
    if (!plumb::ParseLogLevel(value, &level)) {
      std::fprintf(stderr, "plumb: unknown log level '%s'\n", value.c_str());
      return 2;
    }
    plumb::SetLogLevel(level);
  }
  if (args.empty() || args[0] == "help" || args[0] == "--help" || args[0] == "-h") {
    PrintUsage();
    return args.empty() ? 2 : 0;
  }
  auto& commands = plumb::cli::Commands();
  auto it = commands.find(args[0]);
  if (it == commands.end()) {
    std::fprintf(stderr, "plumb: unknown command '%s'\n\n", args[0].c_str());
    PrintUsage();
    return 2;
  }
  const std::vector<std::string> rest(args.begin() + 1, args.end());
  return it->second.run(rest);
}
