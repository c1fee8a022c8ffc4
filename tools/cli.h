// SPDX-License-Identifier: Apache-2.0
// The `plumb` command line: subcommands register themselves here, and share one flag parser.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

namespace plumb::cli {

// argv after the subcommand name; returns the process exit code (0 ok, 1 failure, 2 usage).
using CommandFn = std::function<int(const std::vector<std::string>& args)>;

struct Command {
  std::string name;
  std::string summary;  // One line for `plumb help`.
  CommandFn run;
};

std::map<std::string, Command>& Commands();

struct Registrar {
  Registrar(const std::string& name, const std::string& summary, CommandFn run) {
    Commands()[name] = Command{name, summary, std::move(run)};
  }
};

// Flags of the form --name value, --name=value and bare --switch; repeated flags accumulate.
class Flags {
 public:
  // `switches` are flags that take no value. Unknown flags are errors (see error()).
  Flags(const std::vector<std::string>& args, const std::vector<std::string>& known_with_value,
        const std::vector<std::string>& known_switches = {});
  bool ok() const { return error_.empty(); }
  const std::string& error() const { return error_; }

  bool Has(const std::string& name) const { return values_.count(name) > 0; }
  // The last value of a flag, or `fallback`.
  std::string Get(const std::string& name, const std::string& fallback = "") const;
  std::vector<std::string> GetAll(const std::string& name) const;
  // Parses a number; sets error() and returns fallback on a malformed value.
  double GetDouble(const std::string& name, double fallback);
  long GetInt(const std::string& name, long fallback);
  const std::vector<std::string>& positional() const { return positional_; }

 private:
  std::map<std::string, std::vector<std::string>> values_;
  std::vector<std::string> positional_;
  std::string error_;
};

}  // namespace plumb::cli

#define PLUMB_CLI_CONCAT_INNER(a, b) a##b
#define PLUMB_CLI_CONCAT(a, b) PLUMB_CLI_CONCAT_INNER(a, b)
// PLUMB_CLI_COMMAND("solve", "calibrate from OBS.csv + RIG.yaml", RunSolve);
#define PLUMB_CLI_COMMAND(name, summary, fn) \
  static ::plumb::cli::Registrar PLUMB_CLI_CONCAT(plumb_cli_registrar_, __LINE__)(name, summary, fn)
