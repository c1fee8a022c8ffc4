// SPDX-License-Identifier: Apache-2.0
// The multi-camera calibration pipeline: initialization, bundle, resection, covariance, quality
// and world frame, into a plumb::Calibration.
#include "solver/network/network_calibrate.h"

#include <fmt/format.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cmath>
#include <ctime>
#include <sstream>

#include "solver/logging.h"
#include "solver/math/geometry.h"
#include "solver/math/statistics.h"

namespace plumb {
namespace {

constexpr char kLogCategory[] = "solver.network";

// Instants of the bundle that the active cameras reconstructed (an inlier bead each).
std::vector<char> ReconstructedInstants(const BundleProblem& p) {
  std::vector<char> seen(p.instants.size(), 0);
  for (const BundleObservation& o : p.observations) {
    if (o.inlier && p.cameras[o.camera].active) seen[o.instant] = 1;
  }
  return seen;
}

// Poses inactive cameras by DLT from the reconstructed beads; returns how many were added.
int ResectInactiveCameras(const Dataset& dataset, const NetworkCalibrationOptions& options,
                          BundleProblem* problem, std::vector<std::string>* warnings) {
  if (options.min_resection_instants <= 0) return 0;
  const std::vector<char> seen = ReconstructedInstants(*problem);
  const int nc = static_cast<int>(problem->cameras.size());
  int added = 0;
  for (int c = 0; c < nc; ++c) {
    if (problem->cameras[c].active) continue;
    std::vector<Eigen::Vector3d> points;
    std::vector<Eigen::Vector2d> pixels;
    std::vector<char> instant_used(problem->instants.size(), 0);
    int instants = 0;
    for (const BundleObservation& o : problem->observations) {
      if (o.camera != c || !seen[o.instant]) continue;
      const BundleInstant& in = problem->instants[o.instant];
      points.push_back(problem->fixed_points[in.hanging] +
                       problem->bead_distances_m[o.bead] * in.direction);
      pixels.push_back(o.uv);
      if (!instant_used[o.instant]) {
        instant_used[o.instant] = 1;
        ++instants;
      }
    }
    if (instants < options.min_resection_instants) continue;
    StatusOr<BundleCamera> cam = ResectCamera(points, pixels);
    const std::string name = "camera '" + dataset.rig.cameras[c].id + "'";
    if (!cam.ok()) {
      warnings->push_back(name + ": resection from the other cameras' reconstruction failed: " +
                          cam.status().message());
      continue;
    }
    // Accept only a resection whose median reprojection error is moderate (the bundle then
    // adds distortion): a wrong start would only mislead the bundle.
    std::vector<double> err;
    for (size_t k = 0; k < points.size(); ++k) {
      Eigen::Vector2d px;
      err.push_back(cam->intrinsics.Project(cam->cam_from_world * points[k], &px)
                        ? (px - pixels[k]).norm()
                        : std::numeric_limits<double>::infinity());
    }
    const double median = UpperMedian(std::move(err));
    const CameraInfo& info = dataset.rig.cameras[c];
    const double diagonal = std::hypot(info.width, info.height);
    if (!(median < 0.02 * diagonal)) {
      warnings->push_back(name +
                          ": resection from the other cameras' reconstruction explains its "
                          "beads poorly (median error " +
                          fmt::format("{:.1f}", median) + " px); left uncalibrated");
      continue;
    }
    problem->cameras[c] = *cam;
    // The DLT estimates a skew; a skew the bundle does not estimate is held at its start, so a
    // resected camera would keep the DLT's noisy skew (biasing all its other parameters and,
    // through the shared beads, the other cameras'). Start it at the model's zero skew.
    if (!options.parameterization.estimate_skew) problem->cameras[c].intrinsics.skew = 0.0;
    warnings->push_back(name + ": the 1D method could not start it; posed by resection from " +
                        std::to_string(instants) + " instants reconstructed by the other cameras");
    ++added;
  }
  return added;
}

}  // namespace

Status NetworkCalibrationOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(init.Check());
  PLUMB_RETURN_IF_ERROR(quality.Check());
  if (min_resection_instants < 0) {
    return InvalidArgument("NetworkCalibrationOptions.min_resection_instants must be >= 0");
  }
  if (!(max_relative_focal_stddev > 0.0)) {
    return InvalidArgument("NetworkCalibrationOptions.max_relative_focal_stddev must be > 0");
  }
  return Status::Ok();
}

NetworkStatusOr<NetworkCalibrationResult> CalibrateNetwork(
    const Dataset& dataset, const NetworkCalibrationOptions& options) {
  const auto start = std::chrono::steady_clock::now();
  PLUMB_RETURN_IF_ERROR(options.Check());
  PLUMB_RETURN_IF_ERROR(dataset.Check());
  const int nc = dataset.rig.NumCameras();
  std::vector<std::string> names;
  std::vector<Eigen::Vector2i> sizes;
  for (const CameraInfo& c : dataset.rig.cameras) {
    names.push_back(c.id);
    sizes.emplace_back(c.width, c.height);
  }
  auto progress = [&](const std::string& s) {
    if (options.progress) options.progress(s);
  };
  NetworkCalibrationResult out;
  std::vector<std::string> warnings;
  auto lap = [last = std::chrono::steady_clock::now(), cpu = std::clock()]() mutable {
    const auto now = std::chrono::steady_clock::now();
    const double s = std::chrono::duration<double>(now - last).count();
    const std::clock_t cpu_now = std::clock();
    PLUMB_LOG(kDebug, kLogCategory)
        << "stage: " << s << " s wall, " << static_cast<double>(cpu_now - cpu) / CLOCKS_PER_SEC
        << " s cpu";
    last = now;
    cpu = cpu_now;
    return s;
  };

  // 1. Initial values.
  NetworkInitOptions init_options = options.init;
  init_options.zhang.fix_skew = !options.parameterization.estimate_skew;
  // The starts estimate the fixed model below (no model selection): the joint bundle has the
  // data to pin the rest.
  init_options.zhang.select_distortion = false;
  for (int k = 0; k < kNumDistortionParams; ++k) {
    init_options.zhang.estimate_distortion[k] =
        options.init_distortion[k] && options.parameterization.estimate_distortion[k];
  }
  if (!init_options.progress) init_options.progress = options.progress;
  NetworkStatusOr<NetworkInitResult> init = InitializeNetwork(dataset, init_options);
  if (!init.ok()) {
    if (init.failure().kind == NetworkFailureKind::kPlanarSwing) {
      return NetworkFailure{
          NetworkFailureKind::kPlanarSwing, -1,
          FailedPrecondition("degenerate motion (the string swung in one plane): " +
                             init.status().message())};
    }
    return init.failure();
  }
  for (const std::string& w : init->warnings) warnings.push_back(w);
  BundleProblem problem = std::move(init->problem);
  // Parameters the bundle holds fixed keep their start: the model's values (zero skew), whatever
  // the starts estimated.
  if (!options.parameterization.estimate_skew) {
    for (BundleCamera& cam : problem.cameras) cam.intrinsics.skew = 0.0;
  }
  out.gauge_camera = init->root;
  out.init_seconds = lap();
  // A swing in one plane cannot determine the cameras whatever the bundle does: refuse before
  // spending time on it (the initial directions already show the plane).
  {
    const std::vector<Eigen::Vector3d> spread = DirectionSpreads(problem);
    int used = 0, flat = 0;
    double worst = 0.0;
    for (const Eigen::Vector3d& s : spread) {
      if (s(0) == 0.0) continue;
      ++used;
      if (s(1) < options.quality.min_second_spread || s(2) < options.quality.min_planar_spread) {
        ++flat;
        worst = std::max(worst, s(2));
      }
    }
    if (used > 0 && flat == used) {
      return NetworkFailure{
          NetworkFailureKind::kPlanarSwing, -1,
          FailedPrecondition(
              "degenerate motion: in every hanging the string swung in one plane (or did not "
              "swing; out-of-plane spread of the directions at most " +
              fmt::format("{:.3f}", worst) + ", needs " +
              fmt::format("{:.3f}", options.quality.min_planar_spread) +
              "), which cannot determine the cameras; swing it in ellipses or circles, not back "
              "and forth along one line")};
    }
  }

  NetworkBundleOptions bundle_options = options.bundle;
  bundle_options.parameterization = options.parameterization;
  bundle_options.parameterization.gauge_camera = out.gauge_camera;
  if (!bundle_options.progress) bundle_options.progress = options.progress;

  // 2. Bundle; 3. resection of the cameras the 1D method could not start, and bundle again.
  progress("bundle adjustment of " + std::to_string(problem.observations.size()) + " beads");
  PLUMB_ASSIGN_OR_RETURN(NetworkBundleSummary bundle, SolveNetworkBundle(bundle_options, &problem));
  if (ResectInactiveCameras(dataset, options, &problem, &warnings) > 0) {
    progress("bundle adjustment with the resected cameras");
    PLUMB_ASSIGN_OR_RETURN(bundle, SolveNetworkBundle(bundle_options, &problem));
  }

  out.bundle_seconds = lap();

  // 4. Covariance; cameras the data do not determine are dropped and the bundle repeated.
  NetworkCovarianceOptions cov_options;
  cov_options.parameterization = bundle_options.parameterization;
  cov_options.camera_names = names;
  cov_options.num_threads = bundle_options.num_threads;
  for (int attempt = 0;; ++attempt) {
    NetworkStatusOr<NetworkCovariance> cov = ComputeNetworkCovariance(problem, cov_options);
    int drop = -1;
    std::string reason;
    if (!cov.ok()) {
      drop = cov.failure().camera;
      reason = cov.status().message();
      if (drop < 0 || drop == out.gauge_camera) {
        return NetworkFailure{cov.failure().kind == NetworkFailureKind::kCameraUndetermined
                                  ? NetworkFailureKind::kCameraUndetermined
                                  : NetworkFailureKind::kUndetermined,
                              drop, FailedPrecondition("degenerate data: " + reason)};
      }
    } else {
      for (int c = 0; c < nc; ++c) {
        if (!problem.cameras[c].active) continue;
        const double rel = std::max(cov->StdDev(c, kParamFx) / problem.cameras[c].intrinsics.fx,
                                    cov->StdDev(c, kParamFy) / problem.cameras[c].intrinsics.fy);
        if (rel > options.max_relative_focal_stddev && c != out.gauge_camera) {
          drop = c;
          reason = "its focal length is uncertain by " + fmt::format("{:.1f}", 100.0 * rel) + " %";
          break;
        }
      }
      if (drop < 0) {
        out.covariance = std::move(*cov);
        out.has_covariance = true;
        break;
      }
    }
    if (attempt >= nc) {
      return NetworkFailure{NetworkFailureKind::kCameraUndetermined, drop,
                            FailedPrecondition("degenerate data: " + reason)};
    }
    warnings.push_back("camera '" + names[drop] +
                       "' is left uncalibrated: the data do not determine it (" + reason + ")");
    problem.cameras[drop].active = false;
    PLUMB_ASSIGN_OR_RETURN(bundle, SolveNetworkBundle(bundle_options, &problem));
  }
  out.bundle = bundle;
  out.covariance_seconds = lap();

  // 5. Quality (bundle frame), 6. world frame.
  progress("quality: triangulating beads, coverage, weak parameters");
  QualityOptions quality_options = options.quality;
  if (quality_options.num_threads == 0) quality_options.num_threads = bundle_options.num_threads;
  out.quality = AssessQuality(problem, &out.covariance, names, sizes, quality_options);
  if (out.quality.degenerate) {
    return NetworkFailure{
        NetworkFailureKind::kPlanarSwing, -1,
        FailedPrecondition(
            "degenerate motion: in every hanging the string swung in one plane (or did not "
            "swing), which cannot determine the cameras; swing it in ellipses or circles, not "
            "back and forth along one line")};
  }
  out.quality_seconds = lap();
  int first_camera = -1;
  for (int c = 0; c < nc && first_camera < 0; ++c) {
    if (problem.cameras[c].active) first_camera = c;
  }
  PLUMB_ASSIGN_OR_RETURN(WorldFrame frame, ComputeWorldFrame(problem, first_camera, names));
  out.world_frame = frame;
  const Rigid3d& world_from_bundle = frame.world_from_bundle;
  const Rigid3d bundle_from_world = world_from_bundle.Inverse();
  std::vector<Rigid3d> cam_from_bundle(nc);
  for (int c = 0; c < nc; ++c) cam_from_bundle[c] = problem.cameras[c].cam_from_world;
  TransformBundleProblem(world_from_bundle, &problem);

  // 7. The Calibration.
  Calibration& cal = out.calibration;
  cal.created_unix_ns = std::chrono::duration_cast<std::chrono::nanoseconds>(
                            std::chrono::system_clock::now().time_since_epoch())
                            .count();
  cal.calibration_id = "network-" + std::to_string(cal.created_unix_ns);
  std::vector<char> instant_seen = ReconstructedInstants(problem);
  for (char s : instant_seen) cal.num_instants += s;
  cal.num_observations = out.bundle.num_inliers;
  cal.num_outliers = out.bundle.num_outliers;
  cal.rms_px = out.quality.rms_px;
  for (int c = 0; c < nc; ++c) {
    CameraCalibration cc;
    cc.camera = dataset.rig.cameras[c];
    const CameraQuality& q = out.quality.cameras[c];
    if (!problem.cameras[c].active) {
      const bool started = init->cameras[c].calibrated;
      cc.calibrated = false;
      cc.intrinsics = started ? init->cameras[c].intrinsics : CameraIntrinsics();
      cc.rms_px = 0.0;
      std::string why;
      if (init->cameras[c].num_instants_seen == 0) {
        why = "it saw no bead";
      } else if (started) {
        why =
            "it shares too few instants with the calibrated cameras to be posed "
            "(disconnected); its intrinsics are its single-camera estimate";
        out.disconnected_cameras.push_back(c);
      } else {
        why = "the 1D method could not start it (" + init->cameras[c].message +
              ") and it shares too few instants with the calibrated cameras for resection";
        out.disconnected_cameras.push_back(c);
      }
      cc.warnings.push_back("camera '" + names[c] + "' is not calibrated: " + why);
      for (const std::string& w : cc.warnings) warnings.push_back(w);
      for (double& s : cc.intrinsics_stddev) s = std::nan("");
      for (double& s : cc.distortion_stddev) s = std::nan("");
      cc.pose_covariance.setConstant(std::nan(""));
      cal.cameras.push_back(std::move(cc));
      continue;
    }
    cc.calibrated = true;
    cc.intrinsics = problem.cameras[c].intrinsics;
    cc.cam_from_world = problem.cameras[c].cam_from_world;
    for (int k = 0; k < kNumIntrinsicParams; ++k) {
      cc.intrinsics_stddev[k] = out.covariance.StdDev(c, kParamFx + k);
    }
    for (int k = 0; k < kNumDistortionParams; ++k) {
      cc.distortion_stddev[k] = out.covariance.StdDev(c, kParamK1 + k);
    }
    // Pose covariance in world axes (world frame held fixed relative to the gauge camera).
    const Eigen::Vector3d a = cam_from_bundle[c].rotation * bundle_from_world.translation;
    Eigen::Matrix<double, 6, 6> j = Eigen::Matrix<double, 6, 6>::Identity();
    j.block<3, 3>(3, 0) = -CrossProductMatrix(a);
    cc.pose_covariance = j * out.covariance.PoseCovariance(c) * j.transpose();
    cc.rms_px = q.rms_px;
    cc.num_observations = q.num_observations;
    cc.num_outliers = q.num_outliers;
    cc.num_instants = q.num_instants;
    cc.coverage = q.coverage;
    cc.warnings = q.warnings;
    cal.cameras.push_back(std::move(cc));
  }
  for (const std::string& w : out.quality.warnings) warnings.push_back(w);
  // Fixed points in the order of the hanging ids (the bundle's order).
  for (const Eigen::Vector3d& fp : problem.fixed_points) cal.fixed_points_world.push_back(fp);
  cal.world_frame = frame.description + "; pose uncertainties are relative to camera '" +
                    names[out.gauge_camera] + "' (the gauge of the bundle adjustment)";
  if (out.quality.spacing.num_pairs > 0) {
    cal.bead_spacing_error_pct = out.quality.spacing.std_over_mean_pct;
    cal.bead_spacing_error_mm = out.quality.spacing.rms_error_mm;
  } else {
    cal.bead_spacing_error_pct = std::nan("");
    cal.bead_spacing_error_mm = std::nan("");
    warnings.push_back("bead spacing not measured: no bead was seen by two calibrated cameras");
  }
  if (out.quality.has_suggestion) {
    const Eigen::Vector3d p = world_from_bundle * out.quality.suggested_fixed_point;
    warnings.push_back("suggestion: " + out.quality.suggestion +
                       ", e.g. with the fixed point near (" + fmt::format("{:.2f}", p.x()) + ", " +
                       fmt::format("{:.2f}", p.y()) + ", " + fmt::format("{:.2f}", p.z()) +
                       ") m in the world frame");
  }
  if (!out.disconnected_cameras.empty()) {
    std::ostringstream os;
    os << "disconnected cameras (not calibrated):";
    for (size_t k = 0; k < out.disconnected_cameras.size(); ++k) {
      os << (k ? ", '" : " '") << names[out.disconnected_cameras[k]] << "'";
    }
    warnings.insert(warnings.begin(), os.str());
  }
  cal.warnings = warnings;
  int calibrated = 0;
  for (const CameraCalibration& cc : cal.cameras) calibrated += cc.calibrated ? 1 : 0;
  cal.success = calibrated > 0;
  std::ostringstream msg;
  msg << "calibrated " << calibrated << " of " << nc << " cameras from " << cal.num_observations
      << " beads at " << cal.num_instants << " instants (" << cal.num_outliers << " outliers), rms "
      << fmt::format("{:.3f}", cal.rms_px) << " px";
  if (out.quality.spacing.num_pairs > 0) {
    msg << ", bead spacing " << fmt::format("{:.3f}", cal.bead_spacing_error_pct) << " % ("
        << fmt::format("{:.2f}", cal.bead_spacing_error_mm) << " mm rms)";
  }
  cal.message = msg.str();
  out.problem = std::move(problem);
  out.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  progress(cal.message);
  return out;
}

}  // namespace plumb
