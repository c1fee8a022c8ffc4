// SPDX-License-Identifier: Apache-2.0
// Exports of a Calibration into the formats of the tools users feed it to: OpenCV FileStorage
// YAML, ROS camera_info YAML, a Kalibr camchain.yaml, a COLMAP text model, and CALIB.json.
//
// Every writer goes through the file's own format (cv::FileStorage for OpenCV, a YAML emitter
// for ROS and Kalibr, COLMAP's text rules) and is read back by its real consumer in
// export_calibration_test. Cameras that are not calibrated are left out with a warning: an
// export never carries a pose the solver did not determine. Files are written to a temporary
// name and renamed, so a reader never sees half a file.
#pragma once

#include <string>
#include <vector>

#include "solver/calibration.h"
#include "solver/status.h"

namespace plumb::io {

enum class ExportFormat { kOpenCv, kRos, kKalibr, kColmap, kJson };
const char* ExportFormatName(ExportFormat format);  // "opencv", "ros", "kalibr", "colmap", "json"
// InvalidArgument listing the known names for anything else.
StatusOr<ExportFormat> ParseExportFormat(const std::string& name);

struct ExportReport {
  std::vector<std::string> files;     // Paths written.
  std::vector<std::string> warnings;  // Cameras left out, coefficients a format cannot hold.
};

// Writes `calibration` in `format` into directory `dir` (created if missing):
//   opencv  <id>.yml per camera: image_width, image_height, camera_matrix, distortion_coefficients
//           (1x5, k1 k2 p1 p2 k3), R and T (cam_from_world), rms_px
//   ros     <id>.yaml per camera (sensor_msgs/CameraInfo calibration file, plumb_bob), and
//           extrinsics.yaml: world->camera transforms (translation + quaternion x y z w)
//   kalibr  camchain.yaml: cam0, cam1, ... with pinhole/radtan intrinsics, resolution,
//           T_cn_cnm1 (camera n from camera n-1) and T_cam_world (an extra key)
//   colmap  cameras.txt (OPENCV, or FULL_OPENCV when k3 != 0), images.txt (world->camera
//           quaternion QW QX QY QZ and translation), empty points3D.txt; principal points in
//           COLMAP's pixel convention (centre of the top-left pixel at 0.5, 0.5)
//   json    CALIB.json (solver/io/calibration_json.h)
// FailedPrecondition when no camera is calibrated; IoError naming the path on write failure.
StatusOr<ExportReport> ExportCalibration(const Calibration& calibration, ExportFormat format,
                                         const std::string& dir);

// The individual writers (same contract).
StatusOr<ExportReport> ExportOpenCv(const Calibration& calibration, const std::string& dir);
StatusOr<ExportReport> ExportRos(const Calibration& calibration, const std::string& dir);
StatusOr<ExportReport> ExportKalibr(const Calibration& calibration, const std::string& dir);
StatusOr<ExportReport> ExportColmap(const Calibration& calibration, const std::string& dir);

// A file-name-safe version of a camera id (anything but [A-Za-z0-9._-] becomes '_').
std::string SafeFileName(const std::string& id);

}  // namespace plumb::io
