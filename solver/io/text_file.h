// SPDX-License-Identifier: Apache-2.0
// The text helpers of plumb (the file readers of solver/io, the capture backends' options, the
// daemon's configuration and environment, the CLI): whole-file reads, CSV lines, natural file
// order, and strict, locale-independent number parsing (use these, not strtol/strtod/getline).
#pragma once

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "solver/status.h"

namespace plumb::io {

// The bytes of the file at `path`; NotFound when it does not exist, IoError when it cannot be
// read (a directory, no permission).
StatusOr<std::string> ReadTextFile(const std::string& path);
// Writes `text` to `path` (replacing it); IoError naming the path on failure.
Status WriteTextFile(const std::string& path, const std::string& text);

// `text` without leading/trailing spaces, tabs, CR and LF.
std::string_view Trim(std::string_view text);
// `text` with the ASCII letters A-Z in lower case (whatever the locale).
std::string AsciiLower(std::string_view text);
// The items with `separator` between them ("a, b, c" for ", ").
std::string Join(const std::vector<std::string>& items, std::string_view separator);

// Natural order of file names: runs of digits compare as numbers ("frame2" < "frame10"); names
// equal but for zero padding order the longer run first ("x01" < "x1"), so the order is total.
bool NaturalLess(const std::string& a, const std::string& b);

// Splits one CSV line into `fields`: RFC 4180 quoting within the line ("a ""b""" is one field
// a "b"), unquoted fields trimmed, spaces around a quoted field ignored; "a,,b" and "a," keep
// their empty fields. False with `error` on a malformed quote.
bool SplitCsvLine(std::string_view line, std::vector<std::string>* fields, std::string* error);

// Strict parsers: the whole (already trimmed) text must be the number; a leading '+' is allowed.
// ParseDouble accepts "nan"/"inf" (callers check finiteness to give the right message).
bool ParseDouble(std::string_view text, double* value);
// Also accepts an integral floating-point spelling ("12.0", "1e3") within the int64 range.
bool ParseInt64(std::string_view text, int64_t* value);
bool ParseInt(std::string_view text, int* value);

// Shortest text that reads back to exactly `value` ("nan"/"inf" for non-finite values).
std::string FormatDouble(double value);

}  // namespace plumb::io
