// SPDX-License-Identifier: Apache-2.0
// The dispatcher from a Dataset to a Calibration, and the single-camera path.
#include "solver/calibrate.h"

#include <array>
#include <cmath>
#include <limits>
#include <string>

#include "solver/logging.h"

namespace plumb {
namespace {

constexpr char kLogCategory[] = "solver";

}  // namespace

Status CalibrateOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(zhang1d.Check().WithContext("zhang1d"));
  return network.Check().WithContext("network");
}

Status SetDistortionChoice(const std::string& choice, CalibrateOptions* options) {
  const bool select = choice == "auto" || choice.rfind("auto:", 0) == 0;
  const std::string model = choice == "auto" ? "k1k2p1p2" : (select ? choice.substr(5) : choice);
  std::array<bool, kNumDistortionParams> estimate{};
  if (!ParseDistortionModel(model, &estimate)) {
    std::string names;
    for (const std::string& name : DistortionPresetNames()) names += name + ", ";
    std::string coefficients;
    for (const char* name : kDistortionParamNames) {
      coefficients += (coefficients.empty() ? "" : ",") + std::string(name);
    }
    return InvalidArgument("'" + choice + "' is not auto, auto:MODEL or a MODEL (" +
                           names.substr(0, names.size() - 2) + " or a list of " + coefficients +
                           ")");
  }
  options->zhang1d.select_distortion = select;
  options->zhang1d.estimate_distortion = estimate;
  options->network.parameterization.estimate_distortion = estimate;
  return Status::Ok();
}

double ImageCoverage(const std::vector<Eigen::Vector2d>& points, int width, int height, int grid) {
  if (width <= 0 || height <= 0 || grid <= 0) return 0.0;
  std::vector<bool> cell(static_cast<size_t>(grid) * grid, false);
  for (const auto& p : points) {
    // Pixel centres run from -0.5 to size - 0.5 (OpenCV convention).
    const int cx = static_cast<int>(std::floor((p.x() + 0.5) * grid / width));
    const int cy = static_cast<int>(std::floor((p.y() + 0.5) * grid / height));
    if (cx < 0 || cy < 0 || cx >= grid || cy >= grid) continue;
    cell[static_cast<size_t>(cy) * grid + cx] = true;
  }
  int filled = 0;
  for (bool b : cell) filled += b ? 1 : 0;
  return static_cast<double>(filled) / cell.size();
}

StatusOr<Calibration> CalibrateSingleCamera(const Dataset& dataset, CameraIndex camera,
                                            const CalibrateOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  if (camera.value() < 0 || camera.value() >= dataset.rig.NumCameras()) {
    return OutOfRange("camera index " + std::to_string(camera.value()) + " is not in the rig");
  }
  const CameraInfo& info = dataset.rig.cameras[camera.value()];
  PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(
      Zhang1dInput input, Zhang1dInput::FromDataset(dataset, camera), "camera '" + info.id + "'");
  PLUMB_ASSIGN_OR_RETURN_WITH_CONTEXT(Zhang1dResult r, CalibrateZhang1d(input, options.zhang1d),
                                      "camera '" + info.id + "'");
  if (!r.summary.success) {
    return FailedPrecondition("camera '" + info.id +
                              "' cannot be calibrated: " + r.summary.message);
  }

  Calibration calib = NewCalibration();

  CameraCalibration cam;
  cam.camera = info;
  cam.intrinsics = r.state.intrinsics;
  cam.cam_from_world = Rigid3d();  // World frame = this camera's frame.
  cam.intrinsics_stddev = r.covariance.camera.intrinsics_stddev;
  cam.distortion_stddev = r.covariance.camera.distortion_stddev;
  cam.pose_covariance.setZero();  // The pose is the definition of the world frame: exact.
  cam.calibrated = true;
  cam.rms_px = r.rms_px;
  cam.num_observations = r.num_observations;
  cam.num_outliers = r.num_outliers;
  cam.num_instants = r.num_instants;
  std::vector<Eigen::Vector2d> points;
  for (const StringObservation& o : input.observations) {
    points.insert(points.end(), o.uv.begin(), o.uv.end());
  }
  cam.coverage = ImageCoverage(points, info.width, info.height);
  cam.warnings = r.warnings;
  cam.distortion_model = r.distortion_model;
  cam.distortion_selection = r.distortion_selection;
  if (cam.coverage < 0.25) {
    cam.warnings.push_back("the beads cover only " +
                           std::to_string(static_cast<int>(std::lround(100.0 * cam.coverage))) +
                           " % of the image: the distortion and the principal point are "
                           "poorly observed outside that area");
  }
  calib.cameras.push_back(cam);
  calib.fixed_points_world = r.state.fixed_points_in_cam;
  calib.world_frame =
      "single camera: the frame of camera '" + info.id +
      "' (origin at its optical centre, x right, y down, z along the optical axis, metres); "
      "fixed points in that frame, one per hanging in ascending hanging order";
  calib.rms_px = r.rms_px;
  // The spacing of freely triangulated beads needs two cameras.
  calib.bead_spacing_error_pct = std::numeric_limits<double>::quiet_NaN();
  calib.bead_spacing_error_mm = std::numeric_limits<double>::quiet_NaN();
  calib.num_instants = r.num_instants;
  calib.num_observations = r.num_observations;
  calib.num_outliers = r.num_outliers;
  calib.success = true;
  calib.message = "camera '" + info.id + "': " + r.summary.message;
  for (const std::string& w : cam.warnings) {
    calib.warnings.push_back("camera '" + info.id + "': " + w);
  }
  PLUMB_LOG(kInfo, kLogCategory) << calib.message;
  return calib;
}

StatusOr<Calibration> Calibrate(const Dataset& dataset, const CalibrateOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  PLUMB_RETURN_IF_ERROR(dataset.Check());
  if (dataset.points.empty()) return InvalidArgument("the dataset holds no bead observation");
  if (dataset.rig.NumCameras() == 1 && dataset.rig.string.AnyFree()) {
    return FailedPrecondition(
        "camera '" + dataset.rig.cameras[0].id +
        "': one camera cannot be calibrated from a free-moving wand (string.motion: free; "
        "chapter 2.5.1): the wand needs two or more cameras, or a string with a fixed point");
  }
  if (dataset.rig.NumCameras() == 1) return CalibrateSingleCamera(dataset, CameraIndex(0), options);
  NetworkCalibrationOptions network = options.network;
  network.init.zhang = options.zhang1d;
  PLUMB_ASSIGN_OR_RETURN(NetworkCalibrationResult result, CalibrateNetwork(dataset, network));
  PLUMB_LOG(kInfo, kLogCategory) << result.calibration.message;
  return std::move(result.calibration);
}

}  // namespace plumb
