// SPDX-License-Identifier: Apache-2.0
// A calibration (CALIB.json, solver/io/calibration_json.h) checked against the ground truth of
// `plumb simulate` (ground_truth.json): intrinsics and the poses relative to camera 0, each error
// within 6 of the standard deviations the calibration reports plus a floor for what they cannot
// know (a tracker's systematic error on rendered beads; 0 for exact geometry). Relative poses
// only: the world frame of a wand room is camera 0's, and a fixed hanging's vertical comes from
// the swing (not what these tests check). The cameras are matched by id.
#pragma once

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <string>

#include "solver/calibration.h"
#include "solver/math/constants.h"
#include "solver/rigid3.h"

namespace plumb::truth_check {

struct Floors {
  double focal_fraction = 1e-3;  // Of the true focal length.
  double principal_point_px = 0.5;
  double rotation_deg = 0.05;
  double position_mm = 3.0;
};

struct Worst {
  double focal_pct = 0, principal_point_px = 0, rotation_deg = 0, position_mm = 0;
  double bound_used = 0;  // The largest error / bound of all checks (< 1 passes).
};

inline Eigen::Matrix3d Matrix3(const nlohmann::json& rows) {
  Eigen::Matrix3d m;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) m(r, c) = rows.at(r).at(c).get<double>();
  }
  return m;
}

inline Rigid3d TruePose(const nlohmann::json& camera) {
  const auto& t = camera.at("t_cam_from_world");
  return Rigid3d(Eigen::Quaterniond(Matrix3(camera.at("R_cam_from_world"))),
                 Eigen::Vector3d(t[0].get<double>(), t[1].get<double>(), t[2].get<double>()));
}

// Checks every camera of `c` (all calibrated, as many as in the truth) and prints the worst
// errors under `label`.
inline Worst ExpectMatchesTruth(const Calibration& c, const nlohmann::json& truth,
                                const Floors& floors, const std::string& label) {
  Worst worst;
  const nlohmann::json& cams = truth.at("cameras");
  EXPECT_EQ(c.cameras.size(), cams.size());
  if (c.cameras.empty() || c.cameras.size() != cams.size()) return worst;
  auto truth_of = [&](const std::string& id) -> const nlohmann::json* {
    for (const auto& t : cams) {
      if (t.at("id").get<std::string>() == id) return &t;
    }
    return nullptr;
  };
  const CameraCalibration& ref = c.cameras[0];
  const nlohmann::json* true_ref = truth_of(ref.camera.id);
  EXPECT_NE(true_ref, nullptr) << ref.camera.id;
  if (true_ref == nullptr) return worst;
  const Rigid3d true_ref_pose = TruePose(*true_ref);
  for (const CameraCalibration& cam : c.cameras) {
    const nlohmann::json* t = truth_of(cam.camera.id);
    EXPECT_NE(t, nullptr) << cam.camera.id;
    if (t == nullptr) continue;
    EXPECT_TRUE(cam.calibrated) << cam.camera.id;
    const Eigen::Matrix3d K = Matrix3(t->at("K"));
    const double true_k[4] = {K(0, 0), K(1, 1), K(0, 2), K(1, 2)};
    const auto value = cam.intrinsics.IntrinsicParams();
    for (int k = 0; k < 4; ++k) {
      const double sd = cam.intrinsics_stddev[k];
      EXPECT_TRUE(std::isfinite(sd) && sd > 0) << cam.camera.id << " parameter " << k;
      const double floor = k < 2 ? floors.focal_fraction * true_k[k] : floors.principal_point_px;
      const double error = std::abs(value[k] - true_k[k]);
      worst.bound_used = std::max(worst.bound_used, error / (6 * sd + floor));
      EXPECT_LE(error, 6 * sd + floor) << cam.camera.id << " parameter " << k << ": " << value[k]
                                       << " vs " << true_k[k] << ", sd " << sd;
    }
    worst.focal_pct = std::max({worst.focal_pct, 100 * std::abs(value[0] / true_k[0] - 1),
                                100 * std::abs(value[1] / true_k[1] - 1)});
    worst.principal_point_px = std::max(
        {worst.principal_point_px, std::abs(value[2] - true_k[2]), std::abs(value[3] - true_k[3])});
    if (&cam == &ref) continue;
    // cam_from_ref, estimated and true; the camera's centre in the reference camera's frame.
    const Rigid3d rel = cam.cam_from_world * ref.cam_from_world.Inverse();
    const Rigid3d true_rel = TruePose(*t) * true_ref_pose.Inverse();
    const double rot_deg =
        Eigen::AngleAxisd(rel.rotation * true_rel.rotation.inverse()).angle() * 180 / kPi;
    const double pos_mm =
        1000 * (rel.Inverse().translation - true_rel.Inverse().translation).norm();
    // The two poses' sigmas added (both are relative to the bundle's gauge camera).
    const double sd_rot_deg = std::sqrt(cam.pose_covariance.topLeftCorner<3, 3>().trace() +
                                        ref.pose_covariance.topLeftCorner<3, 3>().trace()) *
                              180 / kPi;
    const double sd_pos_mm =
        1000 * std::sqrt(cam.pose_covariance.bottomRightCorner<3, 3>().trace() +
                         ref.pose_covariance.bottomRightCorner<3, 3>().trace());
    worst.bound_used = std::max({worst.bound_used, rot_deg / (6 * sd_rot_deg + floors.rotation_deg),
                                 pos_mm / (6 * sd_pos_mm + floors.position_mm)});
    EXPECT_LE(rot_deg, 6 * sd_rot_deg + floors.rotation_deg)
        << cam.camera.id << ", sd " << sd_rot_deg << " deg";
    EXPECT_LE(pos_mm, 6 * sd_pos_mm + floors.position_mm)
        << cam.camera.id << ", sd " << sd_pos_mm << " mm";
    worst.rotation_deg = std::max(worst.rotation_deg, rot_deg);
    worst.position_mm = std::max(worst.position_mm, pos_mm);
  }
  std::printf(
      "%s: rms %.3f px; worst focal %.3f %%, principal point %.2f px, relative rotation %.4f deg, "
      "relative position %.2f mm; %.0f %% of the tightest bound used\n",
      label.c_str(), c.rms_px, worst.focal_pct, worst.principal_point_px, worst.rotation_deg,
      worst.position_mm, 100 * worst.bound_used);
  return worst;
}

}  // namespace plumb::truth_check
