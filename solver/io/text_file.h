// SPDX-License-Identifier: Apache-2.0
// Small text helpers shared by the file readers of solver/io: whole-file reads and strict,
// locale-independent number parsing.
#pragma once

#include <cstdint>
#include <string>
#include <string_view>

#include "solver/status.h"

namespace plumb::io {

// The bytes of the file at `path`; NotFound when it does not exist, IoError when it cannot be
// read (a directory, no permission).
StatusOr<std::string> ReadTextFile(const std::string& path);
// Writes `text` to `path` (replacing it); IoError naming the path on failure.
Status WriteTextFile(const std::string& path, const std::string& text);

// `text` without leading/trailing spaces, tabs, CR and LF.
std::string_view Trim(std::string_view text);

// Strict parsers: the whole (already trimmed) text must be the number; a leading '+' is allowed.
// ParseDouble accepts "nan"/"inf" (callers check finiteness to give the right message).
bool ParseDouble(std::string_view text, double* value);
// Also accepts an integral floating-point spelling ("12.0", "1e3") within the int64 range.
bool ParseInt64(std::string_view text, int64_t* value);
bool ParseInt(std::string_view text, int* value);

// Shortest text that reads back to exactly `value` ("nan"/"inf" for non-finite values).
std::string FormatDouble(double value);

}  // namespace plumb::io
