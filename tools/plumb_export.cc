// SPDX-License-Identifier: Apache-2.0
// `plumb export`: CALIB.json -> OpenCV, ROS, Kalibr, COLMAP or JSON files in a folder. Thin
// wiring over solver/io/export_calibration.
#include <cstdio>
#include <optional>
#include <string>
#include <vector>

#include "solver/io/calibration_json.h"
#include "solver/io/export_calibration.h"
#include "tools/cli.h"

namespace plumb {
namespace {

constexpr char kDescription[] =
    "plumb export CALIB.json --format opencv|ros|kalibr|colmap|json --out DIR\n\n"
    "Writes the calibration of CALIB.json (from plumb solve or plumbd) in the format of the\n"
    "tool it is meant for, into DIR (created if missing):\n"
    "  opencv  <camera>.yml per camera (cv::FileStorage: camera_matrix,\n"
    "          distortion_coefficients k1 k2 p1 p2 k3, R and T cam_from_world; shutter,\n"
    "          time_offset_ns and line_delay_ns with their sd when the solve estimated them)\n"
    "  ros     <camera>.yaml per camera (camera_info, plumb_bob) and extrinsics.yaml\n"
    "  kalibr  camchain.yaml (pinhole-radtan, T_cn_cnm1 chained from the previous camera)\n"
    "  colmap  cameras.txt (OPENCV), images.txt (world-to-camera poses), points3D.txt\n"
    "  json    calibration.json (CALIB.json itself)\n"
    "Cameras that are not calibrated are left out with a warning.";

int RunExport(const std::vector<std::string>& args) {
  cli::Parser parser("export", kDescription,
                     "exit status: 0 written, 1 bad CALIB.json or write failure, 2 usage");
  std::string calib_path;
  std::vector<std::string> format_names;
  std::string out;
  bool quiet = false;
  CLI::App& app = parser.app();
  app.add_option("calib", calib_path, "CALIB.json to export")->required();
  app.add_option("--format", format_names,
                 "opencv, ros, kalibr, colmap or json; repeated: each in its own subfolder")
      ->required()
      ->allow_extra_args(false);  // One value per --format.
  app.add_option("--out", out, "output folder")->required();
  app.add_flag("--quiet", quiet, "do not list the files written");
  if (std::optional<int> code = parser.Parse(args)) return *code;
  std::vector<io::ExportFormat> formats;
  for (const std::string& name : format_names) {
    StatusOr<io::ExportFormat> format = io::ParseExportFormat(name);
    if (!format.ok()) {
      std::fprintf(stderr, "plumb export: --format: %s\n", format.status().message().c_str());
      return 2;
    }
    formats.push_back(*format);
  }
  StatusOr<Calibration> calibration = ReadCalibrationJson(calib_path);
  if (!calibration.ok()) {
    std::fprintf(stderr, "plumb export: %s\n", calibration.status().message().c_str());
    return 1;
  }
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
    if (!quiet) {
      for (const std::string& f : report->files) std::printf("%s\n", f.c_str());
    }
  }
  return 0;
}

}  // namespace
}  // namespace plumb

PLUMB_CLI_COMMAND("export", "write CALIB.json as OpenCV, ROS, Kalibr, COLMAP or JSON files",
                  plumb::RunExport);
