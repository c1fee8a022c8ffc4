// SPDX-License-Identifier: Apache-2.0
// Tests of the calibration exports, each read back by its real consumer: cv::FileStorage for
// OpenCV, PyYAML (the project's venv) for ROS camera_info and Kalibr camchain, COLMAP's text
// rules for cameras.txt/images.txt, and the CALIB.json reader.
#include "solver/io/export_calibration.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>
#include <sstream>

#include "solver/io/calibration_json.h"

namespace plumb::io {
namespace {

namespace fs = std::filesystem;

Calibration Sample() {
  Calibration c;
  c.created_unix_ns = 1700000000000000000LL;
  c.calibration_id = "export-test";
  c.success = true;
  c.world_frame = "origin at the fixed point, +Z up";
  const double angles[3] = {0.3, -1.1, 2.4};
  for (int k = 0; k < 3; ++k) {
    CameraCalibration cam;
    cam.camera = {k == 2 ? "cam/2" : "cam" + std::to_string(k), 1280 + 8 * k, 720 + 4 * k};
    cam.intrinsics.fx = 1000.5 + 10 * k;
    cam.intrinsics.fy = 1001.25 + 10 * k;
    cam.intrinsics.cx = 640.125 - k;
    cam.intrinsics.cy = 359.75 + k;
    cam.intrinsics.dist = {-0.21 + 0.01 * k, 0.07, 0.0011, -0.0007, k == 1 ? 0.013 : 0.0};
    cam.cam_from_world = Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(
                                     angles[k], Eigen::Vector3d(1, -2, 0.5 + k).normalized())),
                                 Eigen::Vector3d(0.3 * k, -1.2, 3.5 - k));
    cam.calibrated = true;
    cam.rms_px = 0.3 + 0.01 * k;
    if (k != 1) {  // Free-running cameras' clocks (cam1's not estimated).
      cam.time_offset_ns = k == 0 ? 0.0 : -1234.5;
      cam.time_offset_stddev_ns = k == 0 ? 0.0 : 12.25;
      cam.line_delay_ns = k == 0 ? 0.0 : 15000.5;
      cam.line_delay_stddev_ns = k == 0 ? 0.0 : 3.5;
      if (k == 2) cam.camera.shutter = Shutter::kRolling;
    }
    c.cameras.push_back(cam);
  }
  CameraCalibration lost;
  lost.camera = {"lost", 640, 480};
  lost.calibrated = false;
  c.cameras.insert(c.cameras.begin() + 1, lost);
  c.fixed_points_world = {{0, 0, 0}};
  return c;
}

fs::path TempDir(const std::string& name) {
  fs::path dir =
      fs::temp_directory_path() / ("plumb_export_test_" + name + "_" + std::to_string(::getpid()));
  fs::remove_all(dir);
  return dir;
}

std::string PythonPath() {
  const char* src = std::getenv("PLUMB_SOURCE_DIR");
  if (src != nullptr) {
    const fs::path venv = fs::path(src) / ".venv" / "bin" / "python";
    if (fs::exists(venv)) return venv.string();
  }
  return "python3";
}

// Loads a YAML file with PyYAML's safe_load and returns it as JSON; empty json on failure.
nlohmann::json LoadWithPyYaml(const fs::path& file, std::string* error) {
  const std::string cmd = PythonPath() +
                          " -c 'import json, sys, yaml; "
                          "print(json.dumps(yaml.safe_load(open(sys.argv[1]))))' '" +
                          file.string() + "' 2>&1";
  FILE* pipe = ::popen(cmd.c_str(), "r");
  if (pipe == nullptr) {
    *error = "cannot run " + cmd;
    return nullptr;
  }
  std::string out;
  char buffer[4096];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0) out.append(buffer, n);
  const int rc = ::pclose(pipe);
  if (rc != 0) {
    *error = "PyYAML failed on " + file.string() + ": " + out;
    return nullptr;
  }
  return nlohmann::json::parse(out, nullptr, false);
}

bool HavePyYaml() {
  return std::system((PythonPath() + " -c 'import yaml' >/dev/null 2>&1").c_str()) == 0;
}

Eigen::Matrix3d CvToEigen3(const cv::Mat& m) {
  Eigen::Matrix3d e;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) e(i, j) = m.at<double>(i, j);
  }
  return e;
}

TEST(ExportCalibration, ParsesFormatNames) {
  for (ExportFormat f : {ExportFormat::kOpenCv, ExportFormat::kRos, ExportFormat::kKalibr,
                         ExportFormat::kColmap, ExportFormat::kJson}) {
    StatusOr<ExportFormat> parsed = ParseExportFormat(ExportFormatName(f));
    ASSERT_TRUE(parsed.ok());
    EXPECT_EQ(*parsed, f);
  }
  StatusOr<ExportFormat> bad = ParseExportFormat("matlab");
  ASSERT_FALSE(bad.ok());
  EXPECT_EQ(bad.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(bad.status().message().find("opencv"), std::string::npos);
}

TEST(ExportCalibration, OpenCvFilesReadBackWithFileStorage) {
  const Calibration cal = Sample();
  const fs::path dir = TempDir("opencv");
  StatusOr<ExportReport> report = ExportCalibration(cal, ExportFormat::kOpenCv, dir.string());
  ASSERT_TRUE(report.ok()) << report.status().message();
  EXPECT_EQ(report->files.size(), 3u);
  ASSERT_EQ(report->warnings.size(), 1u);
  EXPECT_NE(report->warnings[0].find("lost"), std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "lost.yml"));
  for (const CameraCalibration& cam : cal.cameras) {
    if (!cam.calibrated) continue;
    const fs::path file = dir / (SafeFileName(cam.camera.id) + ".yml");
    cv::FileStorage in(file.string(), cv::FileStorage::READ);
    ASSERT_TRUE(in.isOpened()) << file;
    cv::Mat k, d, r, t;
    in["camera_matrix"] >> k;
    in["distortion_coefficients"] >> d;
    in["R"] >> r;
    in["T"] >> t;
    EXPECT_EQ(static_cast<int>(in["image_width"]), cam.camera.width);
    EXPECT_EQ(static_cast<int>(in["image_height"]), cam.camera.height);
    EXPECT_EQ(static_cast<std::string>(in["camera_id"]), cam.camera.id);
    ASSERT_EQ(k.rows, 3);
    ASSERT_EQ(d.total(), 5u);
    EXPECT_LT((CvToEigen3(k) - cam.intrinsics.K()).norm(), 1e-12);
    for (int j = 0; j < 5; ++j) EXPECT_DOUBLE_EQ(d.at<double>(j), cam.intrinsics.dist[j]);
    EXPECT_LT((CvToEigen3(r) - cam.cam_from_world.RotationMatrix()).norm(), 1e-12);
    for (int j = 0; j < 3; ++j) {
      EXPECT_NEAR(t.at<double>(j), cam.cam_from_world.translation[j], 1e-12);
    }
    EXPECT_EQ(static_cast<std::string>(in["shutter"]), ShutterName(cam.camera.shutter));
    if (std::isfinite(cam.time_offset_ns)) {
      EXPECT_DOUBLE_EQ(static_cast<double>(in["time_offset_ns"]), cam.time_offset_ns);
      EXPECT_DOUBLE_EQ(static_cast<double>(in["time_offset_stddev_ns"]), cam.time_offset_stddev_ns);
    } else {
      EXPECT_TRUE(in["time_offset_ns"].empty());
    }
    if (std::isfinite(cam.line_delay_ns)) {
      EXPECT_DOUBLE_EQ(static_cast<double>(in["line_delay_ns"]), cam.line_delay_ns);
    }
  }
  EXPECT_TRUE(fs::exists(dir / "cam_2.yml"));  // The '/' of "cam/2" is made file-safe.
  fs::remove_all(dir);
}

TEST(ExportCalibration, RosCameraInfoAndExtrinsicsReadBackWithPyYaml) {
  if (!HavePyYaml()) GTEST_SKIP() << "PyYAML is not installed for " << PythonPath();
  const Calibration cal = Sample();
  const fs::path dir = TempDir("ros");
  StatusOr<ExportReport> report = ExportCalibration(cal, ExportFormat::kRos, dir.string());
  ASSERT_TRUE(report.ok()) << report.status().message();
  std::string error;
  for (const CameraCalibration& cam : cal.cameras) {
    if (!cam.calibrated) continue;
    const nlohmann::json y = LoadWithPyYaml(dir / (SafeFileName(cam.camera.id) + ".yaml"), &error);
    ASSERT_TRUE(y.is_object()) << error;
    EXPECT_EQ(y["image_width"], cam.camera.width);
    EXPECT_EQ(y["image_height"], cam.camera.height);
    EXPECT_EQ(y["camera_name"], cam.camera.id);
    EXPECT_EQ(y["distortion_model"], "plumb_bob");
    EXPECT_EQ(y["camera_matrix"]["rows"], 3);
    EXPECT_EQ(y["camera_matrix"]["cols"], 3);
    const Eigen::Matrix3d k = cam.intrinsics.K();
    for (int i = 0; i < 9; ++i) {
      EXPECT_DOUBLE_EQ(y["camera_matrix"]["data"][i].get<double>(), k(i / 3, i % 3));
    }
    for (int j = 0; j < 5; ++j) {
      EXPECT_DOUBLE_EQ(y["distortion_coefficients"]["data"][j].get<double>(),
                       cam.intrinsics.dist[j]);
    }
    EXPECT_EQ(y["projection_matrix"]["data"].size(), 12u);
    EXPECT_EQ(y["rectification_matrix"]["data"].size(), 9u);
  }
  const nlohmann::json ex = LoadWithPyYaml(dir / "extrinsics.yaml", &error);
  ASSERT_TRUE(ex.is_object()) << error;
  ASSERT_EQ(ex["cameras"].size(), 3u);
  int n = 0;
  for (const CameraCalibration& cam : cal.cameras) {
    if (!cam.calibrated) continue;
    const nlohmann::json& e = ex["cameras"][n++];
    EXPECT_EQ(e["camera_name"], cam.camera.id);
    const auto& q = e["cam_from_world"]["rotation_xyzw"];
    const Eigen::Quaterniond rq(q[3].get<double>(), q[0].get<double>(), q[1].get<double>(),
                                q[2].get<double>());
    EXPECT_LT((rq.toRotationMatrix() - cam.cam_from_world.RotationMatrix()).norm(), 1e-12);
    // world_from_cam composed with cam_from_world is the identity.
    const auto& p = e["world_from_cam"]["rotation_xyzw"];
    const auto& pt = e["world_from_cam"]["translation"];
    const Rigid3d world_from_cam(
        Eigen::Quaterniond(p[3].get<double>(), p[0].get<double>(), p[1].get<double>(),
                           p[2].get<double>()),
        Eigen::Vector3d(pt[0].get<double>(), pt[1].get<double>(), pt[2].get<double>()));
    const Rigid3d id = world_from_cam * cam.cam_from_world;
    EXPECT_LT(id.translation.norm(), 1e-12);
    EXPECT_LT((id.RotationMatrix() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  }
  fs::remove_all(dir);
}

TEST(ExportCalibration, KalibrCamchainChainsTheCamerasAndReadsBackWithPyYaml) {
  if (!HavePyYaml()) GTEST_SKIP() << "PyYAML is not installed for " << PythonPath();
  const Calibration cal = Sample();
  const fs::path dir = TempDir("kalibr");
  StatusOr<ExportReport> report = ExportCalibration(cal, ExportFormat::kKalibr, dir.string());
  ASSERT_TRUE(report.ok()) << report.status().message();
  // The uncalibrated camera and the k3 of cam1 are reported.
  ASSERT_EQ(report->warnings.size(), 2u);
  std::string error;
  const nlohmann::json y = LoadWithPyYaml(dir / "camchain.yaml", &error);
  ASSERT_TRUE(y.is_object()) << error;
  ASSERT_EQ(y.size(), 3u);
  std::vector<const CameraCalibration*> calibrated;
  for (const CameraCalibration& cam : cal.cameras) {
    if (cam.calibrated) calibrated.push_back(&cam);
  }
  auto matrix = [](const nlohmann::json& t) {
    Eigen::Matrix4d m;
    for (int i = 0; i < 4; ++i) {
      for (int j = 0; j < 4; ++j) m(i, j) = t[i][j].get<double>();
    }
    return m;
  };
  auto homogeneous = [](const Rigid3d& r) {
    Eigen::Matrix4d m = Eigen::Matrix4d::Identity();
    m.topLeftCorner<3, 3>() = r.RotationMatrix();
    m.topRightCorner<3, 1>() = r.translation;
    return m;
  };
  for (size_t n = 0; n < calibrated.size(); ++n) {
    const nlohmann::json& c = y["cam" + std::to_string(n)];
    const CameraCalibration& cam = *calibrated[n];
    EXPECT_EQ(c["camera_model"], "pinhole");
    EXPECT_EQ(c["distortion_model"], "radtan");
    EXPECT_DOUBLE_EQ(c["intrinsics"][0].get<double>(), cam.intrinsics.fx);
    EXPECT_DOUBLE_EQ(c["intrinsics"][1].get<double>(), cam.intrinsics.fy);
    EXPECT_DOUBLE_EQ(c["intrinsics"][2].get<double>(), cam.intrinsics.cx);
    EXPECT_DOUBLE_EQ(c["intrinsics"][3].get<double>(), cam.intrinsics.cy);
    ASSERT_EQ(c["distortion_coeffs"].size(), 4u);
    for (int j = 0; j < 4; ++j) {
      EXPECT_DOUBLE_EQ(c["distortion_coeffs"][j].get<double>(), cam.intrinsics.dist[j]);
    }
    EXPECT_EQ(c["resolution"][0], cam.camera.width);
    EXPECT_EQ(c["resolution"][1], cam.camera.height);
    if (n == 0) {
      EXPECT_FALSE(c.contains("T_cn_cnm1"));
      continue;
    }
    // T_cn_cnm1 maps points of the previous camera into this one.
    const Eigen::Matrix4d expected =
        homogeneous(cam.cam_from_world) * homogeneous(calibrated[n - 1]->cam_from_world).inverse();
    EXPECT_LT((matrix(c["T_cn_cnm1"]) - expected).norm(), 1e-12);
  }
  fs::remove_all(dir);
}

// COLMAP's text rules: '#' comments, cameras.txt "CAMERA_ID MODEL WIDTH HEIGHT PARAMS[]",
// images.txt two lines per image "IMAGE_ID QW QX QY QZ TX TY TZ CAMERA_ID NAME" and the points.
TEST(ExportCalibration, ColmapTextModelFollowsColmapRules) {
  const Calibration cal = Sample();
  const fs::path dir = TempDir("colmap");
  StatusOr<ExportReport> report = ExportCalibration(cal, ExportFormat::kColmap, dir.string());
  ASSERT_TRUE(report.ok()) << report.status().message();
  ASSERT_TRUE(fs::exists(dir / "points3D.txt"));
  std::vector<const CameraCalibration*> calibrated;
  for (const CameraCalibration& cam : cal.cameras) {
    if (cam.calibrated) calibrated.push_back(&cam);
  }
  std::ifstream cameras(dir / "cameras.txt");
  std::string line;
  size_t n = 0;
  while (std::getline(cameras, line)) {
    if (line.empty() || line[0] == '#') continue;
    ASSERT_LT(n, calibrated.size());
    const CameraCalibration& cam = *calibrated[n];
    std::istringstream row(line);
    int id, w, h;
    std::string model;
    row >> id >> model >> w >> h;
    std::vector<double> params;
    double v;
    while (row >> v) params.push_back(v);
    EXPECT_EQ(id, static_cast<int>(n + 1));
    EXPECT_EQ(w, cam.camera.width);
    EXPECT_EQ(h, cam.camera.height);
    const bool full = cam.intrinsics.dist[kK3] != 0.0;
    EXPECT_EQ(model, full ? "FULL_OPENCV" : "OPENCV");
    ASSERT_EQ(params.size(), full ? 12u : 8u) << line;
    EXPECT_DOUBLE_EQ(params[0], cam.intrinsics.fx);
    EXPECT_DOUBLE_EQ(params[1], cam.intrinsics.fy);
    EXPECT_DOUBLE_EQ(params[2], cam.intrinsics.cx + 0.5);  // COLMAP's pixel centre convention.
    EXPECT_DOUBLE_EQ(params[3], cam.intrinsics.cy + 0.5);
    for (int j = 0; j < 4; ++j) EXPECT_DOUBLE_EQ(params[4 + j], cam.intrinsics.dist[j]);
    if (full) {
      EXPECT_DOUBLE_EQ(params[8], cam.intrinsics.dist[kK3]);
      EXPECT_EQ(params[9], 0.0);
    }
    ++n;
  }
  EXPECT_EQ(n, calibrated.size());
  std::ifstream images(dir / "images.txt");
  std::vector<std::string> data;
  while (std::getline(images, line)) {
    if (!line.empty() && line[0] == '#') continue;
    data.push_back(line);
  }
  ASSERT_GE(data.size(), 2 * calibrated.size() - 1);
  for (size_t k = 0; k < calibrated.size(); ++k) {
    std::istringstream row(data[2 * k]);
    int id, camera_id;
    double qw, qx, qy, qz, tx, ty, tz;
    std::string name;
    ASSERT_TRUE(row >> id >> qw >> qx >> qy >> qz >> tx >> ty >> tz >> camera_id >> name)
        << data[2 * k];
    EXPECT_EQ(id, static_cast<int>(k + 1));
    EXPECT_EQ(camera_id, id);
    EXPECT_EQ(name, SafeFileName(calibrated[k]->camera.id));
    const Rigid3d& truth = calibrated[k]->cam_from_world;
    EXPECT_NEAR(std::hypot(std::hypot(qw, qx), std::hypot(qy, qz)), 1.0, 1e-12);
    EXPECT_GE(qw, 0.0);
    const Eigen::Matrix3d r = Eigen::Quaterniond(qw, qx, qy, qz).toRotationMatrix();
    EXPECT_LT((r - truth.RotationMatrix()).norm(), 1e-12);
    EXPECT_LT((Eigen::Vector3d(tx, ty, tz) - truth.translation).norm(), 1e-12);
    EXPECT_TRUE(data[2 * k + 1].empty());  // No 2D points.
  }
  fs::remove_all(dir);
}

TEST(ExportCalibration, JsonRoundTrips) {
  const Calibration cal = Sample();
  const fs::path dir = TempDir("json");
  StatusOr<ExportReport> report = ExportCalibration(cal, ExportFormat::kJson, dir.string());
  ASSERT_TRUE(report.ok()) << report.status().message();
  StatusOr<Calibration> back = ReadCalibrationJson((dir / "calibration.json").string());
  ASSERT_TRUE(back.ok()) << back.status().message();
  ASSERT_EQ(back->cameras.size(), cal.cameras.size());
  for (size_t c = 0; c < cal.cameras.size(); ++c) {
    EXPECT_EQ(back->cameras[c].camera.id, cal.cameras[c].camera.id);
    EXPECT_EQ(back->cameras[c].calibrated, cal.cameras[c].calibrated);
    EXPECT_DOUBLE_EQ(back->cameras[c].intrinsics.fx, cal.cameras[c].intrinsics.fx);
  }
  fs::remove_all(dir);
}

TEST(ExportCalibration, RefusesNothingToExportAndUnwritableFolders) {
  Calibration none = Sample();
  for (CameraCalibration& c : none.cameras) c.calibrated = false;
  const fs::path dir = TempDir("refuse");
  for (ExportFormat f : {ExportFormat::kOpenCv, ExportFormat::kRos, ExportFormat::kKalibr,
                         ExportFormat::kColmap, ExportFormat::kJson}) {
    StatusOr<ExportReport> r = ExportCalibration(none, f, dir.string());
    ASSERT_FALSE(r.ok()) << ExportFormatName(f);
    EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);
  }
  // A regular file where the folder should be.
  fs::create_directories(dir);
  const fs::path file = dir / "a_file";
  std::ofstream(file) << "x";
  for (ExportFormat f : {ExportFormat::kOpenCv, ExportFormat::kRos, ExportFormat::kKalibr,
                         ExportFormat::kColmap, ExportFormat::kJson}) {
    StatusOr<ExportReport> r = ExportCalibration(Sample(), f, (file / "sub").string());
    ASSERT_FALSE(r.ok()) << ExportFormatName(f);
    EXPECT_EQ(r.status().code(), StatusCode::kIoError) << r.status().message();
    EXPECT_NE(r.status().message().find("a_file"), std::string::npos) << r.status().message();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace plumb::io
