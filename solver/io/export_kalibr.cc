// SPDX-License-Identifier: Apache-2.0
// Kalibr export: camchain.yaml with pinhole/radtan cameras chained by T_cn_cnm1.
#include <yaml-cpp/yaml.h>

#include <cmath>

#include "solver/io/export_calibration.h"
#include "solver/io/export_util.h"

namespace plumb::io {
namespace {

void EmitTransform(YAML::Emitter* out, const char* key, const Rigid3d& t) {
  const Eigen::Matrix<double, 3, 4> m = t.Matrix();
  *out << YAML::Key << key << YAML::Value << YAML::BeginSeq;
  for (int i = 0; i < 3; ++i) {
    *out << YAML::Flow << YAML::BeginSeq << m(i, 0) << m(i, 1) << m(i, 2) << m(i, 3)
         << YAML::EndSeq;
  }
  *out << YAML::Flow << YAML::BeginSeq << 0.0 << 0.0 << 0.0 << 1.0 << YAML::EndSeq;
  *out << YAML::EndSeq;
}

}  // namespace

StatusOr<ExportReport> ExportKalibr(const Calibration& calibration, const std::string& dir) {
  PLUMB_RETURN_IF_ERROR(PrepareExportDirectory(calibration, dir));
  ExportReport report;
  YAML::Emitter out;
  out.SetDoublePrecision(17);
  out << YAML::BeginMap;
  int n = 0;
  const CameraCalibration* previous = nullptr;
  for (const CameraCalibration& cam : calibration.cameras) {
    if (!cam.calibrated) {
      report.warnings.push_back("camera '" + cam.camera.id + "' is not calibrated: not exported");
      continue;
    }
    const CameraIntrinsics& in = cam.intrinsics;
    if (in.dist[kK3] != 0.0) {
      report.warnings.push_back("camera '" + cam.camera.id +
                                "': Kalibr's radtan model has no k3 (" +
                                std::to_string(in.dist[kK3]) + "); it is dropped");
    }
    if (in.skew != 0.0) {
      report.warnings.push_back("camera '" + cam.camera.id +
                                "': Kalibr's pinhole model has no skew; it is dropped");
    }
    out << YAML::Key << "cam" + std::to_string(n) << YAML::Value << YAML::BeginMap;
    out << YAML::Key << "camera_model" << YAML::Value << "pinhole";
    out << YAML::Key << "intrinsics" << YAML::Value << YAML::Flow << YAML::BeginSeq << in.fx
        << in.fy << in.cx << in.cy << YAML::EndSeq;
    out << YAML::Key << "distortion_model" << YAML::Value << "radtan";
    out << YAML::Key << "distortion_coeffs" << YAML::Value << YAML::Flow << YAML::BeginSeq
        << in.dist[kK1] << in.dist[kK2] << in.dist[kP1] << in.dist[kP2] << YAML::EndSeq;
    out << YAML::Key << "resolution" << YAML::Value << YAML::Flow << YAML::BeginSeq
        << cam.camera.width << cam.camera.height << YAML::EndSeq;
    out << YAML::Key << "rostopic" << YAML::Value << "/" + cam.camera.id + "/image_raw";
    if (previous != nullptr) {
      EmitTransform(&out, "T_cn_cnm1", cam.cam_from_world * previous->cam_from_world.Inverse());
    }
    // Not a Kalibr key: the camera's pose in plumb's world frame (cam_from_world).
    EmitTransform(&out, "T_cam_world", cam.cam_from_world);
    out << YAML::EndMap;
    previous = &cam;
    ++n;
  }
  out << YAML::EndMap;
  const std::string path = dir + "/camchain.yaml";
  PLUMB_RETURN_IF_ERROR(WriteFileAtomically(path, std::string(out.c_str()) + "\n"));
  report.files.push_back(path);
  return report;
}

}  // namespace plumb::io
