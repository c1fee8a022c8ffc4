// SPDX-License-Identifier: Apache-2.0
// CALIB.json of the offline contract: a Calibration written as JSON, and read back.
//
// Top level: "format" ("plumb-calibration"), "version" (1), "calibration_id",
// "created_unix_ns", "success", "message", "world_frame" (its definition in words),
// "fixed_points_world" ([[x, y, z], ...] metres, one per hanging), "rms_px",
// "bead_spacing_error_pct", "bead_spacing_error_mm" (null when not measurable, with
// "bead_spacing_error_note" saying why), "num_instants", "num_observations", "num_outliers",
// "warnings", and "cameras", each with "id", "image_size" [w, h], "K" (3x3, [[fx, skew, cx],
// [0, fy, cy], [0, 0, 1]]), "dist" [k1, k2, p1, p2, k3] (OpenCV order), "R_cam_from_world"
// (3x3), "t_cam_from_world" [x, y, z] metres (x_cam = R x_world + t), "rms_px", "K_stddev"
// {fx, fy, cx, cy, skew} and "dist_stddev" {k1, k2, p1, p2, k3} (1-sigma, pixels and unitless;
// 0 for a parameter held fixed), "pose_covariance" (6x6: small rotation on the left of R in
// rad, then t in m), "calibrated", "num_observations", "num_outliers", "num_instants",
// "coverage", "warnings". At the top level too, "suggested_hangings": where to hang the string
// next, best first,
// each with "fixed_point_world" [x, y, z] (metres, world frame, on the plane of the fixed
// points), "predicted_mean_center_stddev_m" and "predicted_max_center_stddev_m" (the mean and
// largest camera-centre standard deviation predicted after a hanging there),
// "current_mean_center_stddev_m", "current_max_center_stddev_m" (now) and "cameras_gaining"
// (ids, the largest gain first). Non-finite numbers are written as null (JSON has no NaN) and read
// back as NaN.
#pragma once

#include <string>

#include "solver/calibration.h"
#include "solver/status.h"

namespace plumb {

// The JSON text (2-space indented), numbers in shortest round-trip form.
std::string CalibrationToJson(const Calibration& calibration);
Status WriteCalibrationJson(const std::string& path, const Calibration& calibration);

// Parses CALIB.json; errors name `source` and the offending key (cameras[1].K, ...). Keys it
// does not know are ignored, so that later versions may add fields.
StatusOr<Calibration> ParseCalibrationJson(const std::string& text,
                                           const std::string& source = "CALIB.json");
StatusOr<Calibration> ReadCalibrationJson(const std::string& path);

}  // namespace plumb
