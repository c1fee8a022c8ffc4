// SPDX-License-Identifier: Apache-2.0
// `plumb export`: CALIB.json -> OpenCV, ROS, Kalibr, COLMAP or JSON files in a folder. Thin
// wiring over solver/io/export_calibration.
#include <cstdio>
#include <string>
#include <vector>

#include "solver/io/calibration_json.h"
#include "solver/io/export_calibration.h"
#include "tools/cli.h"

namespace plumb {
namespace {

void PrintHelp() {
  std::printf(
      "usage: plumb export CALIB.json --format opencv|ros|kalibr|colmap|json --out DIR\n\n"
      "Writes the calibration of CALIB.json (from plumb solve or plumbd) in the format of the\n"
      "tool it is meant for, into DIR (created if missing):\n"
      "  opencv  <camera>.yml per camera (cv::FileStorage: camera_matrix,\n"
      "          distortion_coefficients k1 k2 p1 p2 k3, R and T cam_from_world)\n"
      "  ros     <camera>.yaml per camera (camera_info, plumb_bob) and extrinsics.yaml\n"
      "  kalibr  camchain.yaml (pinhole-radtan, T_cn_cnm1 chained from the previous camera)\n"
      "  colmap  cameras.txt (OPENCV), images.txt (world-to-camera poses), points3D.txt\n"
      "  json    calibration.json (CALIB.json itself)\n"
      "--format may be repeated. Cameras that are not calibrated are left out with a warning.\n\n"
      "exit status: 0 written, 1 bad CALIB.json or write failure, 2 usage\n");
}

int RunExport(const std::vector<std::string>& args) {
  cli::Flags flags(args, {"format", "out"}, {"help", "quiet"});
  if (flags.Has("help")) {
    PrintHelp();
    return 0;
  }
  if (!flags.ok()) {
    std::fprintf(stderr, "plumb export: %s (see plumb export --help)\n", flags.error().c_str());
    return 2;
  }
  if (flags.positional().size() != 1 || !flags.Has("format") || !flags.Has("out")) {
    std::fprintf(stderr,
                 "plumb export: expected CALIB.json --format opencv|ros|kalibr|colmap|json "
                 "--out DIR (see plumb export --help)\n");
    return 2;
  }
  std::vector<io::ExportFormat> formats;
  for (const std::string& name : flags.GetAll("format")) {
    StatusOr<io::ExportFormat> format = io::ParseExportFormat(name);
    if (!format.ok()) {
      std::fprintf(stderr, "plumb export: --format: %s\n", format.status().message().c_str());
      return 2;
    }
    formats.push_back(*format);
  }
  StatusOr<Calibration> calibration = ReadCalibrationJson(flags.positional()[0]);
  if (!calibration.ok()) {
    std::fprintf(stderr, "plumb export: %s\n", calibration.status().message().c_str());
    return 1;
  }
  const std::string out = flags.Get("out");
  for (io::ExportFormat format : formats) {
    // With several formats, each goes into its own subfolder.
    const std::string dir = formats.size() > 1 ? out + "/" + io::ExportFormatName(format) : out;
    StatusOr<io::ExportReport> report = io::ExportCalibration(*calibration, format, dir);
    if (!report.ok()) {
      std::fprintf(stderr, "plumb export: %s: %s\n", io::ExportFormatName(format),
                   report.status().message().c_str());
      return 1;
    }
    for (const std::string& w : report->warnings) {
      std::fprintf(stderr, "plumb export: warning: %s\n", w.c_str());
    }
    if (!flags.Has("quiet")) {
      for (const std::string& f : report->files) std::printf("%s\n", f.c_str());
    }
  }
  return 0;
}

}  // namespace
}  // namespace plumb

PLUMB_CLI_COMMAND("export", "write CALIB.json as OpenCV, ROS, Kalibr, COLMAP or JSON files",
                  plumb::RunExport);
