// SPDX-License-Identifier: Apache-2.0
// Shared pieces of the libFuzzer harnesses: property checks that abort (libFuzzer reports them
// as crashes, with the input) and a private scratch folder for the parsers that read files.
#pragma once

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <string>

#include "solver/logging.h"

namespace plumb::fuzz {

[[noreturn]] inline void Fail(const char* file, int line, const char* what) {
  std::fprintf(stderr, "%s:%d: property violated: %s\n", file, line, what);
  std::abort();
}

// A folder of this process, removed at exit: in /dev/shm when it is there (the file harnesses
// write every input), else in $TMPDIR or /tmp.
inline const std::string& ScratchDir() {
  static const std::string kDir = [] {
    std::string base = "/dev/shm";
    if (::access(base.c_str(), W_OK) != 0) {
      const char* tmp = std::getenv("TMPDIR");
      base = tmp != nullptr && *tmp != '\0' ? tmp : "/tmp";
    }
    std::string pattern = base + "/plumb-fuzz-XXXXXX";
    if (::mkdtemp(pattern.data()) == nullptr) Fail(__FILE__, __LINE__, "mkdtemp");
    static std::string to_remove;
    to_remove = pattern;
    std::atexit([] {
      std::error_code ec;
      std::filesystem::remove_all(to_remove, ec);
    });
    return pattern;
  }();
  return kDir;
}

// Silences plumb's log (rejected inputs log warnings; a fuzzer makes millions of them).
inline void QuietLogs() {
  static const bool kDone = [] {
    SetLogLevel(LogLevel::kOff);
    return true;
  }();
  (void)kDone;
}

// Replaces the file at `path` with `size` bytes of `data`.
inline void WriteFile(const std::string& path, const uint8_t* data, size_t size) {
  std::FILE* f = std::fopen(path.c_str(), "wb");
  if (f == nullptr) Fail(__FILE__, __LINE__, "cannot create a scratch file");
  const bool ok = size == 0 || std::fwrite(data, 1, size, f) == size;
  if (std::fclose(f) != 0 || !ok) Fail(__FILE__, __LINE__, "cannot write a scratch file");
}

}  // namespace plumb::fuzz

// Aborts with the failed condition when a property of the parsed result does not hold.
#define PLUMB_FUZZ_CHECK(condition) \
  ((condition) ? (void)0 : ::plumb::fuzz::Fail(__FILE__, __LINE__, #condition))
