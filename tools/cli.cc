// SPDX-License-Identifier: Apache-2.0
// The subcommand table and the flag parser of `plumb`.
#include "tools/cli.h"

#include <algorithm>
#include <cerrno>
#include <cstdlib>

#include "solver/io/text_file.h"

namespace plumb::cli {

std::map<std::string, Command>& Commands() {
  static std::map<std::string, Command> commands;
  return commands;
}

Flags::Flags(const std::vector<std::string>& args, const std::vector<std::string>& known_with_value,
             const std::vector<std::string>& known_switches) {
  auto contains = [](const std::vector<std::string>& v, const std::string& s) {
    return std::find(v.begin(), v.end(), s) != v.end();
  };
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    if (a.size() < 3 || a.compare(0, 2, "--") != 0) {
      positional_.push_back(a);
      continue;
    }
    std::string name = a.substr(2);
    std::string value;
    bool has_value = false;
    const size_t eq = name.find('=');
    if (eq != std::string::npos) {
      value = name.substr(eq + 1);
      name = name.substr(0, eq);
      has_value = true;
    }
    if (contains(known_switches, name)) {
      if (has_value) {
        error_ = "--" + name + " takes no value";
        return;
      }
      values_[name].push_back("1");
    } else if (contains(known_with_value, name)) {
      if (!has_value) {
        if (i + 1 >= args.size()) {
          error_ = "--" + name + " needs a value";
          return;
        }
        value = args[++i];
      }
      values_[name].push_back(value);
    } else {
      error_ = "unknown flag --" + name;
      return;
    }
  }
}

std::string Flags::Get(const std::string& name, const std::string& fallback) const {
  auto it = values_.find(name);
  return it == values_.end() ? fallback : it->second.back();
}

std::vector<std::string> Flags::GetAll(const std::string& name) const {
  auto it = values_.find(name);
  return it == values_.end() ? std::vector<std::string>{} : it->second;
}

double Flags::GetDouble(const std::string& name, double fallback) {
  if (!Has(name)) return fallback;
  const std::string v = Get(name);
  double d = 0.0;
  if (!io::ParseDouble(v, &d)) {
    if (error_.empty()) error_ = "--" + name + ": '" + v + "' is not a number";
    return fallback;
  }
  return d;
}

long Flags::GetInt(const std::string& name, long fallback) {
  if (!Has(name)) return fallback;
  const std::string v = Get(name);
  int64_t n = 0;
  if (!io::ParseInt64(v, &n)) {
    if (error_.empty()) error_ = "--" + name + ": '" + v + "' is not an integer";
    return fallback;
  }
  return n;
}

}  // namespace plumb::cli
