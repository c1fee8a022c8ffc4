// SPDX-License-Identifier: Apache-2.0
// The one logging facility of plumb: leveled messages tagged with a category per module.
//
// Libraries only emit; the application (plumb, plumbd, a test) decides where messages go and
// which level is shown by installing a sink and a threshold. Thread-safe.
#pragma once

#include <functional>
#include <sstream>
#include <string>

namespace plumb {

enum class LogLevel { kDebug = 0, kInfo = 1, kWarning = 2, kError = 3, kOff = 4 };

using LogSink = std::function<void(LogLevel level, const char* category, const std::string& msg)>;

// Installs the sink (nullptr restores the default: stderr, "[level category] message").
void SetLogSink(LogSink sink);
// Messages below `level` are dropped before they are formatted.
void SetLogLevel(LogLevel level);
LogLevel GetLogLevel();
const char* LogLevelName(LogLevel level);
// Parses "debug", "info", "warning", "error", "off".
bool ParseLogLevel(const std::string& text, LogLevel* level);

namespace internal {
void EmitLog(LogLevel level, const char* category, const std::string& msg);

class LogMessage {
 public:
  LogMessage(LogLevel level, const char* category) : level_(level), category_(category) {}
  ~LogMessage() { EmitLog(level_, category_, stream_.str()); }
  std::ostream& stream() { return stream_; }

 private:
  LogLevel level_;
  const char* category_;
  std::ostringstream stream_;
};
}  // namespace internal

}  // namespace plumb

// PLUMB_LOG(kWarning, kLogCategory) << "message " << value;
// with, in the anonymous namespace of each .cc that logs, the category of its folder:
//   constexpr char kLogCategory[] = "solver.zhang1d";  // solver/zhang1d/ (see ARCHITECTURE.md)
#define PLUMB_LOG(level, category)                         \
  if (::plumb::LogLevel::level < ::plumb::GetLogLevel()) { \
  } else                                                   \
    ::plumb::internal::LogMessage(::plumb::LogLevel::level, category).stream()
