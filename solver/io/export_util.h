// SPDX-License-Identifier: Apache-2.0
// Helpers shared by the calibration exporters: the output directory, atomic file writes and
// number formatting.
#pragma once

#include <string>

#include "solver/calibration.h"
#include "solver/status.h"

namespace plumb::io {

// Creates `dir` if needed; FailedPrecondition when no camera of `calibration` is calibrated.
Status PrepareExportDirectory(const Calibration& calibration, const std::string& dir);
// "<path>.tmp-<pid>": where a file is written before CommitTemporary renames it.
std::string TemporaryPath(const std::string& path);
Status CommitTemporary(const std::string& tmp, const std::string& path);
// Writes `text` to `path` atomically (temporary file + rename).
Status WriteFileAtomically(const std::string& path, const std::string& text);

}  // namespace plumb::io
