// SPDX-License-Identifier: Apache-2.0
// The subcommand table and the CLI11 flag parser of `plumb`.
#include "tools/cli.h"

#include <algorithm>
#include <cstdio>
#include <memory>

namespace plumb::cli {

namespace {

constexpr size_t kHelpWidth = 100;  // Columns of --help.
constexpr size_t kFlagColumn = 34;  // Where flag descriptions start.

// Word-wraps `text` to lines of at most `width` characters (a longer word stays whole).
std::string Wrap(const std::string& text, size_t width) {
  std::string out;
  size_t line = 0;
  size_t start = 0;
  while (start < text.size()) {
    size_t end = text.find(' ', start);
    if (end == std::string::npos) end = text.size();
    const std::string word = text.substr(start, end - start);
    if (line > 0 && line + 1 + word.size() > width) {
      out += '\n';
      line = 0;
    } else if (line > 0) {
      out += ' ';
      ++line;
    }
    out += word;
    line += word.size();
    start = end + 1;
  }
  return out;
}

// CLI11's help layout with the house's changes: the command's own synopsis (first line of its
// description) instead of the generic "Usage:" line, and flag descriptions wrapped.
class HelpFormatter : public CLI::Formatter {
 public:
  std::string make_usage(const CLI::App*, std::string) const override { return ""; }
  std::string make_option_desc(const CLI::Option* option) const override {
    return Wrap(CLI::Formatter::make_option_desc(option), kHelpWidth - kFlagColumn);
  }
};

}  // namespace

std::map<std::string, Command>& Commands() {
  static std::map<std::string, Command> commands;
  return commands;
}

Parser::Parser(const std::string& command, const std::string& description,
               const std::string& footer)
    : command_(command), app_(description, "plumb " + command) {
  app_.option_defaults()->always_capture_default();
  app_.allow_extras();  // Reported by Parse() in the house's words, flags apart from arguments.
  if (!footer.empty()) app_.footer(footer);
  auto formatter = std::make_shared<HelpFormatter>();
  formatter->column_width(kFlagColumn);
  app_.formatter(formatter);
}

std::optional<int> Parser::Parse(const std::vector<std::string>& args) {
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes them reversed.
  try {
    app_.parse(reversed);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app_.help().c_str(), stdout);
    return 0;
  } catch (const CLI::ParseError& e) {
    // An unknown flag explains a missing required one ("--obsevations x" lacks --observations).
    if (std::optional<int> code = RefuseExtras()) return code;
    return UsageError(e.what());
  }
  return RefuseExtras();
}

std::optional<int> Parser::RefuseExtras() const {
  for (const std::string& extra : app_.remaining()) {
    if (extra.size() > 2 && extra.compare(0, 2, "--") == 0) {
      return UsageError("unknown flag " + extra.substr(0, extra.find('=')));
    }
    return UsageError("unexpected argument '" + extra + "'");
  }
  return std::nullopt;
}

int Parser::UsageError(const std::string& message) const {
  std::fprintf(stderr, "plumb %s: %s (see plumb %s --help)\n", command_.c_str(), message.c_str(),
               command_.c_str());
  return 2;
}

}  // namespace plumb::cli
