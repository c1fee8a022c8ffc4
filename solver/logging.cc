// SPDX-License-Identifier: Apache-2.0
// Default sink and global threshold of the logging facility.
#include "solver/logging.h"

#include <atomic>
#include <cstdio>
#include <mutex>

namespace plumb {
namespace {

std::mutex& SinkMutex() {
  static std::mutex mutex;
  return mutex;
}
LogSink& Sink() {
  static LogSink sink;
  return sink;
}
std::atomic<int>& Threshold() {
  static std::atomic<int> level{static_cast<int>(LogLevel::kWarning)};
  return level;
}

}  // namespace

void SetLogSink(LogSink sink) {
  std::lock_guard<std::mutex> lock(SinkMutex());
  Sink() = std::move(sink);
}

void SetLogLevel(LogLevel level) { Threshold() = static_cast<int>(level); }

LogLevel GetLogLevel() { return static_cast<LogLevel>(Threshold().load()); }

const char* LogLevelName(LogLevel level) {
  switch (level) {
    case LogLevel::kDebug:
      return "debug";
    case LogLevel::kInfo:
      return "info";
    case LogLevel::kWarning:
      return "warning";
    case LogLevel::kError:
      return "error";
    case LogLevel::kOff:
      return "off";
  }
  return "?";
}

bool ParseLogLevel(const std::string& text, LogLevel* level) {
  for (LogLevel l :
       {LogLevel::kDebug, LogLevel::kInfo, LogLevel::kWarning, LogLevel::kError, LogLevel::kOff}) {
    if (text == LogLevelName(l)) {
      *level = l;
      return true;
    }
  }
  return false;
}

namespace internal {
void EmitLog(LogLevel level, const char* category, const std::string& msg) {
  std::lock_guard<std::mutex> lock(SinkMutex());
  if (Sink()) {
    Sink()(level, category, msg);
    return;
  }
  std::fprintf(stderr, "[%s %s] %s\n", LogLevelName(level), category, msg.c_str());
}
}  // namespace internal

}  // namespace plumb
