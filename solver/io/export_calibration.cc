// SPDX-License-Identifier: Apache-2.0
// Export format names and the dispatcher over the per-format calibration writers.
#include "solver/io/export_calibration.h"

#include "solver/io/calibration_json.h"
#include "solver/io/export_util.h"

namespace plumb::io {
namespace {

constexpr ExportFormat kAllFormats[] = {ExportFormat::kOpenCv, ExportFormat::kRos,
                                        ExportFormat::kKalibr, ExportFormat::kColmap,
                                        ExportFormat::kJson};

}  // namespace

const char* ExportFormatName(ExportFormat format) {
  switch (format) {
    case ExportFormat::kOpenCv:
      return "opencv";
    case ExportFormat::kRos:
      return "ros";
    case ExportFormat::kKalibr:
      return "kalibr";
    case ExportFormat::kColmap:
      return "colmap";
    case ExportFormat::kJson:
      return "json";
  }
  return "unknown";
}

StatusOr<ExportFormat> ParseExportFormat(const std::string& name) {
  std::string known;
  for (ExportFormat format : kAllFormats) {
    if (name == ExportFormatName(format)) return format;
    known += std::string(known.empty() ? "" : "|") + ExportFormatName(format);
  }
  return InvalidArgument("unknown export format '" + name + "' (known: " + known + ")");
}

StatusOr<ExportReport> ExportCalibration(const Calibration& calibration, ExportFormat format,
                                         const std::string& dir) {
  switch (format) {
    case ExportFormat::kOpenCv:
      return ExportOpenCv(calibration, dir);
    case ExportFormat::kRos:
      return ExportRos(calibration, dir);
    case ExportFormat::kKalibr:
      return ExportKalibr(calibration, dir);
    case ExportFormat::kColmap:
      return ExportColmap(calibration, dir);
    case ExportFormat::kJson: {
      PLUMB_RETURN_IF_ERROR(PrepareExportDirectory(calibration, dir));
      ExportReport report;
      const std::string path = dir + "/calibration.json";
      PLUMB_RETURN_IF_ERROR(WriteCalibrationJson(path, calibration));
      report.files.push_back(path);
      for (const CameraCalibration& cam : calibration.cameras) {
        if (!cam.calibrated) {
          report.warnings.push_back("camera '" + cam.camera.id +
                                    "' is not calibrated: written with calibrated=false");
        }
      }
      return report;
    }
  }
  return InvalidArgument("unknown export format");
}

}  // namespace plumb::io
