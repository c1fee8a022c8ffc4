// SPDX-License-Identifier: Apache-2.0
// COLMAP text export: cameras.txt, images.txt (one image per camera, world->camera pose) and an
// empty points3D.txt, following COLMAP's text format and pixel convention.
#include <Eigen/Geometry>
#include <sstream>

#include "solver/io/export_calibration.h"
#include "solver/io/export_util.h"
#include "solver/io/text_file.h"

namespace plumb::io {

StatusOr<ExportReport> ExportColmap(const Calibration& calibration, const std::string& dir) {
  PLUMB_RETURN_IF_ERROR(PrepareExportDirectory(calibration, dir));
  ExportReport report;
  std::ostringstream cameras, images;
  cameras << "# Camera list with one line of data per camera:\n"
          << "#   CAMERA_ID, MODEL, WIDTH, HEIGHT, PARAMS[]\n"
          << "# Exported by plumb; principal points in COLMAP's convention (centre of the "
             "top-left pixel at 0.5, 0.5).\n";
  images << "# Image list with two lines of data per image:\n"
         << "#   IMAGE_ID, QW, QX, QY, QZ, TX, TY, TZ, CAMERA_ID, NAME\n"
         << "#   POINTS2D[] as (X, Y, POINT3D_ID)\n"
         << "# One image per plumb camera; the pose maps world points into the camera.\n";
  int id = 0;
  int num_cameras = 0;
  for (const CameraCalibration& cam : calibration.cameras) {
    if (cam.calibrated) ++num_cameras;
  }
  cameras << "# Number of cameras: " << num_cameras << "\n";
  images << "# Number of images: " << num_cameras << ", mean observations per image: 0\n";
  for (const CameraCalibration& cam : calibration.cameras) {
    if (!cam.calibrated) {
      report.warnings.push_back("camera '" + cam.camera.id + "' is not calibrated: not exported");
      continue;
    }
    ++id;
    const CameraIntrinsics& in = cam.intrinsics;
    if (in.skew != 0.0) {
      report.warnings.push_back("camera '" + cam.camera.id +
                                "': COLMAP's OPENCV model has no skew; it is dropped");
    }
    // OpenCV puts the centre of the top-left pixel at (0, 0), COLMAP at (0.5, 0.5).
    const double cx = in.cx + 0.5, cy = in.cy + 0.5;
    cameras << id << (in.dist[kK3] != 0.0 ? " FULL_OPENCV " : " OPENCV ") << cam.camera.width << " "
            << cam.camera.height << " " << FormatDouble(in.fx) << " " << FormatDouble(in.fy) << " "
            << FormatDouble(cx) << " " << FormatDouble(cy) << " " << FormatDouble(in.dist[kK1])
            << " " << FormatDouble(in.dist[kK2]) << " " << FormatDouble(in.dist[kP1]) << " "
            << FormatDouble(in.dist[kP2]);
    if (in.dist[kK3] != 0.0) {
      // FULL_OPENCV: k3, then the rational denominator k4 k5 k6 = 0 (the same model).
      cameras << " " << FormatDouble(in.dist[kK3]) << " 0 0 0";
    }
    cameras << "\n";
    Eigen::Quaterniond q = cam.cam_from_world.rotation.normalized();
    if (q.w() < 0.0) q.coeffs() = -q.coeffs();
    const Eigen::Vector3d& t = cam.cam_from_world.translation;
    images << id << " " << FormatDouble(q.w()) << " " << FormatDouble(q.x()) << " "
           << FormatDouble(q.y()) << " " << FormatDouble(q.z()) << " " << FormatDouble(t.x()) << " "
           << FormatDouble(t.y()) << " " << FormatDouble(t.z()) << " " << id << " "
           << SafeFileName(cam.camera.id) << "\n\n";
  }
  const std::string points =
      "# 3D point list with one line of data per point:\n"
      "#   POINT3D_ID, X, Y, Z, R, G, B, ERROR, TRACK[] as (IMAGE_ID, POINT2D_IDX)\n"
      "# Number of points: 0, mean track length: 0\n";
  for (const auto& [name, text] :
       {std::pair<std::string, std::string>{"cameras.txt", cameras.str()},
        {"images.txt", images.str()},
        {"points3D.txt", points}}) {
    const std::string path = dir + "/" + name;
    PLUMB_RETURN_IF_ERROR(WriteFileAtomically(path, text));
    report.files.push_back(path);
  }
  return report;
}

}  // namespace plumb::io
