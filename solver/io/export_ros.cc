// SPDX-License-Identifier: Apache-2.0
// ROS export: a camera_info calibration file per calibrated camera (the YAML that
// camera_calibration_parsers reads) and the cameras' extrinsics.
#include <yaml-cpp/yaml.h>

#include <Eigen/Geometry>

#include "solver/io/export_calibration.h"
#include "solver/io/export_util.h"

namespace plumb::io {
namespace {

void EmitMatrix(YAML::Emitter* out, const char* key, int rows, int cols,
                const std::vector<double>& data) {
  *out << YAML::Key << key << YAML::Value << YAML::BeginMap;
  *out << YAML::Key << "rows" << YAML::Value << rows;
  *out << YAML::Key << "cols" << YAML::Value << cols;
  *out << YAML::Key << "data" << YAML::Value << YAML::Flow << YAML::BeginSeq;
  for (double v : data) *out << v;
  *out << YAML::EndSeq << YAML::EndMap;
}

}  // namespace

StatusOr<ExportReport> ExportRos(const Calibration& calibration, const std::string& dir) {
  PLUMB_RETURN_IF_ERROR(PrepareExportDirectory(calibration, dir));
  ExportReport report;
  YAML::Emitter extrinsics;
  extrinsics.SetDoublePrecision(17);
  extrinsics << YAML::BeginMap;
  extrinsics << YAML::Key << "world_frame" << YAML::Value << calibration.world_frame;
  extrinsics << YAML::Key << "cameras" << YAML::Value << YAML::BeginSeq;
  for (const CameraCalibration& cam : calibration.cameras) {
    if (!cam.calibrated) {
      report.warnings.push_back("camera '" + cam.camera.id + "' is not calibrated: not exported");
      continue;
    }
    const CameraIntrinsics& in = cam.intrinsics;
    YAML::Emitter out;
    out.SetDoublePrecision(17);
    out << YAML::BeginMap;
    out << YAML::Key << "image_width" << YAML::Value << cam.camera.width;
    out << YAML::Key << "image_height" << YAML::Value << cam.camera.height;
    out << YAML::Key << "camera_name" << YAML::Value << cam.camera.id;
    EmitMatrix(&out, "camera_matrix", 3, 3,
               {in.fx, in.skew, in.cx, 0.0, in.fy, in.cy, 0.0, 0.0, 1.0});
    out << YAML::Key << "distortion_model" << YAML::Value << "plumb_bob";
    EmitMatrix(&out, "distortion_coefficients", 1, 5,
               {in.dist[0], in.dist[1], in.dist[2], in.dist[3], in.dist[4]});
    EmitMatrix(&out, "rectification_matrix", 3, 3, {1, 0, 0, 0, 1, 0, 0, 0, 1});
    // A monocular camera: P = [K | 0].
    EmitMatrix(&out, "projection_matrix", 3, 4,
               {in.fx, in.skew, in.cx, 0.0, 0.0, in.fy, in.cy, 0.0, 0.0, 0.0, 1.0, 0.0});
    out << YAML::EndMap;
    const std::string path = dir + "/" + SafeFileName(cam.camera.id) + ".yaml";
    PLUMB_RETURN_IF_ERROR(WriteFileAtomically(path, std::string(out.c_str()) + "\n"));
    report.files.push_back(path);

    const Eigen::Quaterniond q = cam.cam_from_world.rotation.normalized();
    extrinsics << YAML::BeginMap;
    extrinsics << YAML::Key << "camera_name" << YAML::Value << cam.camera.id;
    extrinsics << YAML::Key << "parent_frame" << YAML::Value << "world";
    extrinsics << YAML::Key << "child_frame" << YAML::Value << cam.camera.id;
    // The transform that maps world points into the camera (cam_from_world, OpenCV camera axes:
    // x right, y down, z forward).
    extrinsics << YAML::Key << "cam_from_world" << YAML::Value << YAML::BeginMap;
    extrinsics << YAML::Key << "translation" << YAML::Value << YAML::Flow << YAML::BeginSeq
               << cam.cam_from_world.translation.x() << cam.cam_from_world.translation.y()
               << cam.cam_from_world.translation.z() << YAML::EndSeq;
    extrinsics << YAML::Key << "rotation_xyzw" << YAML::Value << YAML::Flow << YAML::BeginSeq
               << q.x() << q.y() << q.z() << q.w() << YAML::EndSeq;
    extrinsics << YAML::EndMap;
    // The camera's pose in the world (what a tf static_transform_publisher takes).
    const Rigid3d world_from_cam = cam.cam_from_world.Inverse();
    const Eigen::Quaterniond p = world_from_cam.rotation.normalized();
    extrinsics << YAML::Key << "world_from_cam" << YAML::Value << YAML::BeginMap;
    extrinsics << YAML::Key << "translation" << YAML::Value << YAML::Flow << YAML::BeginSeq
               << world_from_cam.translation.x() << world_from_cam.translation.y()
               << world_from_cam.translation.z() << YAML::EndSeq;
    extrinsics << YAML::Key << "rotation_xyzw" << YAML::Value << YAML::Flow << YAML::BeginSeq
               << p.x() << p.y() << p.z() << p.w() << YAML::EndSeq;
    extrinsics << YAML::EndMap;
    extrinsics << YAML::EndMap;
  }
  extrinsics << YAML::EndSeq << YAML::EndMap;
  const std::string path = dir + "/extrinsics.yaml";
  PLUMB_RETURN_IF_ERROR(WriteFileAtomically(path, std::string(extrinsics.c_str()) + "\n"));
  report.files.push_back(path);
  return report;
}

}  // namespace plumb::io
