// SPDX-License-Identifier: Apache-2.0
// The `plumb` command line: subcommands register themselves here, and parse their flags with
// CLI11 through one Parser (the same library and conventions as plumbd's command line).
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <map>
#include <optional>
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

// The flags of one subcommand. Options are added to app() bound to variables; the value a
// variable holds when its option is added is the default `--help` shows. Flags take the forms
// --name value and --name=value; a repeated flag bound to a vector accumulates.
//
//   cli::Parser parser("export", "Writes the calibration of CALIB.json ...");
//   std::string out;
//   parser.app().add_option("--out", out, "output folder")->required();
//   if (std::optional<int> code = parser.Parse(args)) return *code;
class Parser {
 public:
  // `description` is the prose above the flags in --help; `footer` (optional) the text below.
  Parser(const std::string& command, const std::string& description,
         const std::string& footer = "");

  CLI::App& app() { return app_; }
  const std::string& command() const { return command_; }

  // Parses `args`. std::nullopt: the command goes on. Otherwise the exit status to return
  // with: 0 after --help (printed on stdout), 2 after a usage error (printed on stderr as
  // "plumb <command>: <what> (see plumb <command> --help)"): an unknown flag, a missing
  // required one, a value that does not convert, an unexpected argument.
  std::optional<int> Parse(const std::vector<std::string>& args);

  // A usage error the command finds itself after Parse(): printed as above; returns 2.
  int UsageError(const std::string& message) const;

 private:
  // The usage error for the first argument nobody took (an unknown flag, an extra argument).
  std::optional<int> RefuseExtras() const;

  std::string command_;
  CLI::App app_;
};

}  // namespace plumb::cli

#define PLUMB_CLI_CONCAT_INNER(a, b) a##b
#define PLUMB_CLI_CONCAT(a, b) PLUMB_CLI_CONCAT_INNER(a, b)
// PLUMB_CLI_COMMAND("solve", "calibrate from OBS.csv + RIG.yaml", RunSolve);
#define PLUMB_CLI_COMMAND(name, summary, fn) \
  static ::plumb::cli::Registrar PLUMB_CLI_CONCAT(plumb_cli_registrar_, __LINE__)(name, summary, fn)
