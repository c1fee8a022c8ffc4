// SPDX-License-Identifier: Apache-2.0
// OpenCV FileStorage YAML export: one file per calibrated camera, written by cv::FileStorage.
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>

#include "solver/io/export_calibration.h"
#include "solver/io/export_util.h"

namespace plumb::io {

StatusOr<ExportReport> ExportOpenCv(const Calibration& calibration, const std::string& dir) {
  PLUMB_RETURN_IF_ERROR(PrepareExportDirectory(calibration, dir));
  ExportReport report;
  for (const CameraCalibration& cam : calibration.cameras) {
    if (!cam.calibrated) {
      report.warnings.push_back("camera '" + cam.camera.id + "' is not calibrated: not exported");
      continue;
    }
    const std::string path = dir + "/" + SafeFileName(cam.camera.id) + ".yml";
    const std::string tmp = TemporaryPath(path);
    try {
      cv::FileStorage fs(tmp, cv::FileStorage::WRITE | cv::FileStorage::FORMAT_YAML);
      if (!fs.isOpened()) return IoError("cannot write " + path);
      const Eigen::Matrix3d k = cam.intrinsics.K();
      cv::Mat camera_matrix(3, 3, CV_64F), dist(1, 5, CV_64F), r(3, 3, CV_64F), t(3, 1, CV_64F);
      const Eigen::Matrix3d rot = cam.cam_from_world.RotationMatrix();
      for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
          camera_matrix.at<double>(i, j) = k(i, j);
          r.at<double>(i, j) = rot(i, j);
        }
        t.at<double>(i, 0) = cam.cam_from_world.translation[i];
      }
      for (int j = 0; j < 5; ++j) dist.at<double>(0, j) = cam.intrinsics.dist[j];
      fs << "camera_id" << cam.camera.id;
      fs << "image_width" << cam.camera.width;
      fs << "image_height" << cam.camera.height;
      fs << "camera_matrix" << camera_matrix;
      fs << "distortion_coefficients" << dist;
      fs << "R" << r;
      fs << "T" << t;
      fs << "rms_px" << cam.rms_px;
      fs << "world_frame" << calibration.world_frame;
      // The clock of a free-running camera, when the solve estimated it (CALIB.json's keys):
      // time_ns + time_offset_ns + line_delay_ns x row is the time of a pixel's exposure.
      fs << "shutter" << ShutterName(cam.camera.shutter);
      if (std::isfinite(cam.time_offset_ns)) {
        fs << "time_offset_ns" << cam.time_offset_ns;
        fs << "time_offset_stddev_ns" << cam.time_offset_stddev_ns;
      }
      if (std::isfinite(cam.line_delay_ns)) {
        fs << "line_delay_ns" << cam.line_delay_ns;
        fs << "line_delay_stddev_ns" << cam.line_delay_stddev_ns;
      }
      fs.release();
    } catch (const cv::Exception& e) {
      std::remove(tmp.c_str());
      return IoError("cannot write " + path + ": " + e.what());
    }
    PLUMB_RETURN_IF_ERROR(CommitTemporary(tmp, path));
    report.files.push_back(path);
  }
  return report;
}

}  // namespace plumb::io
