// SPDX-License-Identifier: Apache-2.0
// Output directory, atomic writes and file names of the calibration exporters.
#include "solver/io/export_util.h"

#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>

#include "solver/io/export_calibration.h"

namespace plumb::io {

std::string SafeFileName(const std::string& id) {
  std::string out = id.empty() ? "camera" : id;
  for (char& c : out) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    c == '.' || c == '_' || c == '-';
    if (!ok) c = '_';
  }
  if (out == "." || out == "..") out = "_" + out;
  return out;
}

Status PrepareExportDirectory(const Calibration& calibration, const std::string& dir) {
  bool any = false;
  for (const CameraCalibration& c : calibration.cameras) any = any || c.calibrated;
  if (!any) return FailedPrecondition("the calibration has no calibrated camera to export");
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec || !std::filesystem::is_directory(dir)) {
    return IoError("cannot create the output directory " + dir +
                   (ec ? ": " + ec.message() : std::string()));
  }
  return Status::Ok();
}

std::string TemporaryPath(const std::string& path) {
  return path + ".tmp-" + std::to_string(::getpid());
}

Status CommitTemporary(const std::string& tmp, const std::string& path) {
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string why = std::strerror(errno);
    std::remove(tmp.c_str());
    return IoError("cannot write " + path + ": " + why);
  }
  return Status::Ok();
}

Status WriteFileAtomically(const std::string& path, const std::string& text) {
  const std::string tmp = TemporaryPath(path);
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return IoError("cannot write " + path + ": " + std::strerror(errno));
    out << text;
    out.flush();
    if (!out) {
      std::remove(tmp.c_str());
      return IoError("cannot write " + path + ": write failed");
    }
  }
  return CommitTemporary(tmp, path);
}

}  // namespace plumb::io
