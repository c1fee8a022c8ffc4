// SPDX-License-Identifier: Apache-2.0
// Tests of CALIB.json: the keys of the offline contract, exact round trip (NaN as null), and the
// errors of the reader.
#include "solver/io/calibration_json.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <nlohmann/json.hpp>

namespace plumb {
namespace {

Calibration Sample() {
  Calibration c;
  c.created_unix_ns = 1700000000123456789LL;
  c.calibration_id = "plumb-test";
  c.success = true;
  c.message = "ok";
  c.world_frame = "the frame of camera 'cam0'";
  CameraCalibration cam;
  cam.camera = {"cam0", 640, 480};
  cam.intrinsics.fx = 1001.25;
  cam.intrinsics.fy = 998.5;
  cam.intrinsics.cx = 321.0 / 3.0;
  cam.intrinsics.cy = 240.125;
  cam.intrinsics.skew = 0.1;
  cam.intrinsics.dist = {-0.2, 0.05, 0.001, -0.002, 0.0};
  cam.cam_from_world =
      Rigid3d(Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized())),
              Eigen::Vector3d(0.1, -0.2, 1.5));
  cam.intrinsics_stddev = {4.5, 4.4, 2.0, 2.1, 0.0};
  cam.distortion_stddev = {0.01, std::nan(""), 0.0, 0.0, 0.0};
  cam.pose_covariance = Eigen::Matrix<double, 6, 6>::Identity() * 1e-6;
  cam.calibrated = true;
  cam.rms_px = 0.51;
  cam.num_observations = 300;
  cam.num_outliers = 2;
  cam.num_instants = 100;
  cam.coverage = 0.4;
  cam.warnings = {"weak"};
  cam.distortion_model = "k1k2p1p2";
  cam.distortion_selection = "selected k1k2p1p2 [none: chi2 840]";
  c.cameras.push_back(cam);
  CameraCalibration second = cam;
  second.camera.id = "7";
  second.calibrated = false;
  c.cameras.push_back(second);
  c.fixed_points_world = {{0.0, 0.35, 1.5}, {-0.1, 0.2, 2.0}};
  c.rms_px = 0.52;
  c.bead_spacing_error_pct = std::nan("");
  c.bead_spacing_error_mm = std::nan("");
  c.num_instants = 100;
  c.num_observations = 600;
  c.num_outliers = 4;
  c.warnings = {"camera 'cam0': weak"};
  return c;
}

TEST(CalibrationJson, WritesTheContractKeys) {
  const nlohmann::json j = nlohmann::json::parse(CalibrationToJson(Sample()));
  EXPECT_EQ(j["format"], "plumb-calibration");
  const auto& cam = j["cameras"][0];
  EXPECT_EQ(cam["id"], "cam0");
  EXPECT_EQ(cam["image_size"], nlohmann::json::array({640, 480}));
  EXPECT_DOUBLE_EQ(cam["K"][0][0].get<double>(), 1001.25);
  EXPECT_DOUBLE_EQ(cam["K"][0][1].get<double>(), 0.1);
  EXPECT_DOUBLE_EQ(cam["K"][1][2].get<double>(), 240.125);
  EXPECT_EQ(cam["K"][2], nlohmann::json::array({0.0, 0.0, 1.0}));
  EXPECT_EQ(cam["dist"].size(), 5u);
  EXPECT_EQ(cam["R_cam_from_world"].size(), 3u);
  EXPECT_DOUBLE_EQ(cam["t_cam_from_world"][2].get<double>(), 1.5);
  EXPECT_DOUBLE_EQ(cam["rms_px"].get<double>(), 0.51);
  EXPECT_DOUBLE_EQ(cam["K_stddev"]["fx"].get<double>(), 4.5);
  EXPECT_DOUBLE_EQ(cam["K_stddev"]["skew"].get<double>(), 0.0);
  EXPECT_TRUE(cam["dist_stddev"]["k2"].is_null());  // NaN.
  EXPECT_EQ(j["fixed_points_world"].size(), 2u);
  EXPECT_DOUBLE_EQ(j["fixed_points_world"][0][1].get<double>(), 0.35);
  EXPECT_TRUE(j["bead_spacing_error_pct"].is_null());
  EXPECT_TRUE(j["bead_spacing_error_mm"].is_null());
  EXPECT_TRUE(j["bead_spacing_error_note"].is_string());
  EXPECT_DOUBLE_EQ(j["rms_px"].get<double>(), 0.52);
  EXPECT_TRUE(j["world_frame"].is_string());
}

TEST(CalibrationJson, RoundTripIsExact) {
  const Calibration a = Sample();
  const std::string path =
      ::testing::TempDir() + "/calibration_json_roundtrip_" + std::to_string(::getpid()) + ".json";
  ASSERT_TRUE(WriteCalibrationJson(path, a).ok());
  auto b = ReadCalibrationJson(path);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  ASSERT_EQ(b->cameras.size(), 2u);
  for (size_t i = 0; i < 2; ++i) {
    const CameraCalibration& x = a.cameras[i];
    const CameraCalibration& y = b->cameras[i];
    EXPECT_EQ(x.camera.id, y.camera.id);
    EXPECT_EQ(x.camera.width, y.camera.width);
    EXPECT_EQ(x.intrinsics.IntrinsicParams(), y.intrinsics.IntrinsicParams());
    EXPECT_EQ(x.intrinsics.dist, y.intrinsics.dist);
    EXPECT_LT((x.cam_from_world.RotationMatrix() - y.cam_from_world.RotationMatrix()).norm(),
              1e-15);
    EXPECT_EQ(x.cam_from_world.translation, y.cam_from_world.translation);
    EXPECT_EQ(x.intrinsics_stddev, y.intrinsics_stddev);
    EXPECT_EQ(x.distortion_stddev[0], y.distortion_stddev[0]);
    EXPECT_TRUE(std::isnan(y.distortion_stddev[1]));
    EXPECT_EQ(x.pose_covariance, y.pose_covariance);
    EXPECT_EQ(x.calibrated, y.calibrated);
    EXPECT_EQ(x.rms_px, y.rms_px);
    EXPECT_EQ(x.num_observations, y.num_observations);
    EXPECT_EQ(x.num_outliers, y.num_outliers);
    EXPECT_EQ(x.num_instants, y.num_instants);
    EXPECT_EQ(x.coverage, y.coverage);
    EXPECT_EQ(x.warnings, y.warnings);
    EXPECT_EQ(x.distortion_model, y.distortion_model);
    EXPECT_EQ(x.distortion_selection, y.distortion_selection);
  }
  EXPECT_EQ(a.fixed_points_world, b->fixed_points_world);
  EXPECT_EQ(a.world_frame, b->world_frame);
  EXPECT_EQ(a.calibration_id, b->calibration_id);
  EXPECT_EQ(a.created_unix_ns, b->created_unix_ns);
  EXPECT_EQ(a.rms_px, b->rms_px);
  EXPECT_TRUE(std::isnan(b->bead_spacing_error_pct));
  EXPECT_EQ(a.num_instants, b->num_instants);
  EXPECT_EQ(a.num_observations, b->num_observations);
  EXPECT_EQ(a.num_outliers, b->num_outliers);
  EXPECT_EQ(a.warnings, b->warnings);
  EXPECT_EQ(a.success, b->success);
}

TEST(CalibrationJson, ReaderNamesTheBadKey) {
  auto expect_error = [](const std::string& text, const std::string& fragment) {
    auto r = ParseCalibrationJson(text, "c.json");
    ASSERT_FALSE(r.ok()) << text;
    EXPECT_NE(r.status().message().find(fragment), std::string::npos) << r.status().message();
  };
  nlohmann::json good = nlohmann::json::parse(CalibrationToJson(Sample()));
  expect_error("{", "not valid JSON");
  expect_error("[]", "expected a JSON object");
  expect_error("{}", "cameras");
  auto with = [&](const std::function<void(nlohmann::json&)>& edit) {
    nlohmann::json j = good;
    edit(j);
    return j.dump();
  };
  expect_error(with([](auto& j) { j["format"] = "other"; }), "format");
  expect_error(with([](auto& j) { j["version"] = 99; }), "newer");
  expect_error(with([](auto& j) { j["cameras"][0].erase("K"); }),
               "cameras[0]: missing required key 'K'");
  expect_error(with([](auto& j) { j["cameras"][1]["K"][1][0] = 5.0; }), "cameras[1].K");
  expect_error(with([](auto& j) { j["cameras"][0]["K"][0] = {1, 2}; }), "3x3");
  expect_error(with([](auto& j) { j["cameras"][0]["dist"] = {0, 0}; }), "cameras[0].dist");
  expect_error(with([](auto& j) { j["cameras"][0]["R_cam_from_world"][0][0] = 2.0; }),
               "not a rotation");
  expect_error(with([](auto& j) { j["cameras"][0]["t_cam_from_world"][1] = "x"; }),
               "cameras[0].t_cam_from_world[1]: expected a number");
  expect_error(with([](auto& j) { j["cameras"][0]["image_size"] = {640}; }), "image_size");
  expect_error(with([](auto& j) { j["cameras"][1]["id"] = "cam0"; }), "appears twice");
  expect_error(with([](auto& j) { j["fixed_points_world"][1] = {1, 2}; }), "fixed_points_world[1]");
  expect_error(with([](auto& j) { j["cameras"][0]["distortion_model"] = 3; }),
               "cameras[0].distortion_model: expected a string");
  // Unknown keys are fine (later versions and the network path may add some).
  auto ok = ParseCalibrationJson(with([](auto& j) {
    j["network"] = {{"anything", 1}};
    j["cameras"][0]["extra"] = true;
  }));
  EXPECT_TRUE(ok.ok()) << ok.status().ToString();
}

TEST(CalibrationJson, SuggestedHangingsRoundTripBestFirst) {
  Calibration a = Sample();
  SuggestedHanging best;
  best.fixed_point_world = {0.4, -0.25, 0.0};
  best.predicted_mean_center_stddev_m = 0.0012;
  best.predicted_max_center_stddev_m = 0.0021;
  best.current_mean_center_stddev_m = 0.0019;
  best.current_max_center_stddev_m = 0.0035;
  best.cameras_gaining = {"7", "cam0"};
  SuggestedHanging next = best;
  next.fixed_point_world = {-0.6, 0.1, 0.0};
  next.predicted_mean_center_stddev_m = 0.0014;
  next.cameras_gaining = {};
  a.suggested_hangings = {best, next};
  const std::string text = CalibrationToJson(a);
  const nlohmann::json j = nlohmann::json::parse(text);
  ASSERT_EQ(j["suggested_hangings"].size(), 2u);
  EXPECT_EQ(j["suggested_hangings"][0]["fixed_point_world"],
            nlohmann::json::array({0.4, -0.25, 0.0}));
  EXPECT_DOUBLE_EQ(j["suggested_hangings"][1]["predicted_mean_center_stddev_m"].get<double>(),
                   0.0014);
  auto b = ParseCalibrationJson(text);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  ASSERT_EQ(b->suggested_hangings.size(), 2u);
  for (size_t k = 0; k < 2; ++k) {
    const SuggestedHanging& x = a.suggested_hangings[k];
    const SuggestedHanging& y = b->suggested_hangings[k];
    EXPECT_EQ(x.fixed_point_world, y.fixed_point_world);
    EXPECT_EQ(x.predicted_mean_center_stddev_m, y.predicted_mean_center_stddev_m);
    EXPECT_EQ(x.predicted_max_center_stddev_m, y.predicted_max_center_stddev_m);
    EXPECT_EQ(x.current_mean_center_stddev_m, y.current_mean_center_stddev_m);
    EXPECT_EQ(x.current_max_center_stddev_m, y.current_max_center_stddev_m);
    EXPECT_EQ(x.cameras_gaining, y.cameras_gaining);
  }
  // A calibration without suggestions writes an empty list; bad entries are named.
  EXPECT_EQ(nlohmann::json::parse(CalibrationToJson(Sample()))["suggested_hangings"],
            nlohmann::json::array());
  nlohmann::json bad = j;
  bad["suggested_hangings"][1]["fixed_point_world"] = {1, 2};
  auto r = ParseCalibrationJson(bad.dump(), "c.json");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("suggested_hangings[1].fixed_point_world"), std::string::npos)
      << r.status().message();
  bad = j;
  bad["suggested_hangings"][0].erase("fixed_point_world");
  EXPECT_FALSE(ParseCalibrationJson(bad.dump()).ok());
}

// The timing keys of DESIGN.md per camera: written when known (absent when not estimated), read
// back exactly; a non-number is refused naming the key.
TEST(CalibrationJson, TimingKeysRoundTrip) {
  Calibration a = Sample();
  a.cameras[0].time_offset_ns = 0.0;
  a.cameras[0].time_offset_stddev_ns = 0.0;
  a.cameras[0].line_delay_ns = 0.0;
  a.cameras[0].line_delay_stddev_ns = 0.0;
  a.cameras[1].time_offset_ns = -7'345'123.25;
  a.cameras[1].time_offset_stddev_ns = 41.5;
  a.cameras[1].line_delay_ns = 24'987.5;
  a.cameras[1].line_delay_stddev_ns = 12.25;
  const std::string text = CalibrationToJson(a);
  const nlohmann::json j = nlohmann::json::parse(text);
  EXPECT_EQ(j["cameras"][1]["time_offset_ns"].get<double>(), -7'345'123.25);
  EXPECT_EQ(j["cameras"][1]["time_offset_stddev_ns"].get<double>(), 41.5);
  EXPECT_EQ(j["cameras"][1]["line_delay_ns"].get<double>(), 24'987.5);
  EXPECT_FALSE(
      nlohmann::json::parse(CalibrationToJson(Sample()))["cameras"][0].contains("time_offset_ns"));
  auto b = ParseCalibrationJson(text);
  ASSERT_TRUE(b.ok()) << b.status().ToString();
  for (size_t i = 0; i < 2; ++i) {
    EXPECT_EQ(b->cameras[i].time_offset_ns, a.cameras[i].time_offset_ns);
    EXPECT_EQ(b->cameras[i].time_offset_stddev_ns, a.cameras[i].time_offset_stddev_ns);
    EXPECT_EQ(b->cameras[i].line_delay_ns, a.cameras[i].line_delay_ns);
    EXPECT_EQ(b->cameras[i].line_delay_stddev_ns, a.cameras[i].line_delay_stddev_ns);
  }
  auto none = ParseCalibrationJson(CalibrationToJson(Sample()));
  ASSERT_TRUE(none.ok());
  EXPECT_TRUE(std::isnan(none->cameras[0].time_offset_ns));
  nlohmann::json bad = j;
  bad["cameras"][1]["time_offset_ns"] = "soon";
  auto r = ParseCalibrationJson(bad.dump(), "c.json");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("time_offset_ns"), std::string::npos) << r.status().message();
}

}  // namespace
}  // namespace plumb
