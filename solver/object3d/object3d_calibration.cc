// SPDX-License-Identifier: Apache-2.0
// 3D-target calibration (seed 2.3): DLT per camera and view, decomposition, joint refinement.
#include "solver/object3d/object3d_calibration.h"

#include <fmt/format.h>

#include <Eigen/LU>
#include <cmath>
#include <limits>
#include <map>
#include <set>
#include <sstream>

#include "solver/calibrate.h"
#include "solver/logging.h"
#include "solver/math/geometry.h"
#include "solver/zhang1d/zhang1d.h"

namespace plumb {
namespace {

constexpr char kNoRefineMessage[] = "DLT and linear distortion (no refinement)";

constexpr const char* kLogCategory = "object3d";
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The observations of one camera in one view.
struct CameraView {
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector2d> uv;
};

using Groups = std::map<std::pair<int, int>, CameraView>;  // (camera, view) -> points.

Groups GroupObservations(const Object3dInput& in) {
  Groups g;
  for (const Object3dObservation& o : in.observations) {
    CameraView& cv = g[{o.camera, o.view}];
    cv.points.push_back(in.points[o.point]);
    cv.uv.push_back(o.uv);
  }
  return g;
}

std::string Where(const Object3dInput& in, int camera, int view) {
  return "camera '" + in.cameras[camera].id + "', view " + std::to_string(in.views[view]);
}

// The camera's pose in one view from its P with the camera's chosen A: [R t] ~ A^-1 P, scaled
// so that R is closest to a rotation and signed so that det R > 0.
Rigid3d PoseWithIntrinsics(const CameraIntrinsics& a, const ProjectionMatrix& p) {
  Eigen::Matrix<double, 3, 4> m = a.K().inverse() * p;
  Eigen::Matrix3d r = m.leftCols<3>();
  const double det = r.determinant();
  const double scale = std::cbrt(std::abs(det)) * (det < 0.0 ? -1.0 : 1.0);
  m /= scale;
  return Rigid3d(Eigen::Quaterniond(NearestRotation(m.leftCols<3>())).normalized(), m.col(3));
}

// Linear starts: per camera the decomposition of the view with the most points, per (camera,
// view) the pose with those intrinsics.
struct LinearStart {
  std::vector<Object3dCameraResult> cameras;
  std::map<std::pair<int, int>, Rigid3d> cam_from_target;
};

StatusOr<LinearStart> LinearStarts(const Object3dInput& in, const Groups& groups,
                                   const Object3dOptions& options) {
  LinearStart out;
  out.cameras.resize(in.cameras.size());
  std::map<std::pair<int, int>, ProjectionMatrix> p_of;
  for (const auto& [key, cv] : groups) {
    StatusOr<DltResult> dlt = EstimateProjectionDlt(cv.points, cv.uv, options.dlt);
    if (!dlt.ok()) return dlt.status().WithContext(Where(in, key.first, key.second));
    p_of[key] = dlt->p;
    Object3dCameraResult& cam = out.cameras[key.first];
    const int best = cam.linear_view;
    if (best < 0 || cv.points.size() > groups.at({key.first, best}).points.size()) {
      StatusOr<ProjectionDecomposition> d = DecomposeProjectionMatrix(dlt->p);
      if (!d.ok()) return d.status().WithContext(Where(in, key.first, key.second));
      cam.linear = *d;
      cam.linear_view = key.second;
    }
  }
  for (size_t c = 0; c < in.cameras.size(); ++c) {
    if (out.cameras[c].linear_view < 0) {
      return FailedPrecondition("camera '" + in.cameras[c].id + "' has no observation");
    }
  }
  for (const auto& [key, p] : p_of) {
    out.cam_from_target[key] = PoseWithIntrinsics(out.cameras[key.first].linear.intrinsics, p);
  }
  return out;
}

// The joint problem: world = view 0's target frame (the gauge). Camera and placement poses are
// chained through shared views from it.
StatusOr<TargetBundleProblem> BuildProblem(const Object3dInput& in, const LinearStart& start,
                                           const Object3dOptions& options) {
  TargetBundleProblem p;
  p.target_points = in.points;
  const size_t nc = in.cameras.size(), nv = in.views.size();
  std::vector<bool> cam_known(nc, false), view_known(nv, false);
  p.cameras.resize(nc);
  p.ref_from_target.assign(nv, Rigid3d());
  p.placement_fixed.assign(nv, false);
  p.placement_fixed[0] = true;
  view_known[0] = true;
  for (bool changed = true; changed;) {
    changed = false;
    for (const auto& [key, pose] : start.cam_from_target) {
      const auto [c, v] = key;
      if (view_known[v] && !cam_known[c]) {
        p.cameras[c].cam_from_ref = pose * p.ref_from_target[v].Inverse();
        cam_known[c] = changed = true;
      } else if (cam_known[c] && !view_known[v]) {
        p.ref_from_target[v] = p.cameras[c].cam_from_ref.Inverse() * pose;
        view_known[v] = changed = true;
      }
    }
  }
  for (size_t c = 0; c < nc; ++c) {
    if (!cam_known[c]) {
      return FailedPrecondition("camera '" + in.cameras[c].id + "' shares no view with view " +
                                std::to_string(in.views[0]) +
                                " (the world frame) through the other cameras");
    }
    TargetCamera& cam = p.cameras[c];
    cam.intrinsics = start.cameras[c].linear.intrinsics;
    cam.fix_skew = options.fix_skew;
    if (cam.fix_skew) cam.intrinsics.skew = 0.0;
  }
  for (const Object3dObservation& o : in.observations) {
    p.observations.push_back({o.camera, o.view, o.point, o.uv});
  }
  return p;
}

void FillCovariance(const Object3dInput& in, const TargetBundleProblem& p,
                    const Object3dOptions& options, Object3dResult* r) {
  StatusOr<TargetCovariance> cov = ComputeTargetCovariance(p);
  if (!cov.ok()) {
    r->summary.success = false;
    r->summary.message = "the target does not determine every parameter: " + cov.status().message();
    return;
  }
  for (size_t c = 0; c < p.cameras.size(); ++c) {
    Object3dCameraResult& cam = r->cameras[c];
    cam.covariance = cov->cameras[c];
    cam.pose_covariance = cov->pose_covariance[c];
    const double rel = cam.covariance.RelativeFocalStddev(cam.intrinsics);
    if (rel > options.max_relative_focal_stddev) {
      r->summary.success = false;
      r->summary.message = "camera '" + in.cameras[c].id +
                           "': the target determines the focal "
                           "length only to " +
                           fmt::format("{:.3g}", 100.0 * rel) + " %";
    }
  }
}

void FillResult(const Object3dInput& in, const TargetModelFit& fit, Object3dResult* r) {
  const TargetBundleProblem& p = fit.problem;
  const TargetResiduals res = ComputeTargetResiduals(p);
  for (size_t c = 0; c < p.cameras.size(); ++c) {
    Object3dCameraResult& cam = r->cameras[c];
    cam.intrinsics = p.cameras[c].intrinsics;
    cam.cam_from_world = p.cameras[c].cam_from_ref;
    cam.rms_px = res.camera_rms_px[c];
    cam.covariance = IntrinsicsCovariance();
  }
  for (const Object3dObservation& o : in.observations) ++r->cameras[o.camera].num_observations;
  r->world_from_target = p.ref_from_target;
  r->estimated_distortion = p.cameras[0].estimate;
  r->distortion_model = DistortionModelName(r->estimated_distortion);
  r->rms_px = res.rms_px;
  r->sigma_px = EstimateNoiseSigma(p);
  r->summary.success = fit.summary.success;
  r->summary.iterations = fit.summary.iterations;
  r->summary.initial_cost = fit.summary.initial_cost;
  r->summary.final_cost = fit.summary.final_cost;
  r->summary.message = fit.summary.message;
}

}  // namespace

Status Object3dInput::Check() const {
  if (cameras.empty()) return InvalidArgument("no camera");
  if (points.size() != point_names.size()) {
    return InvalidArgument("point_names and points differ in length");
  }
  if (views.empty()) return InvalidArgument("no view");
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) {
      return InvalidArgument("point '" + point_names[i] + "' is not finite");
    }
  }
  std::set<std::tuple<int, int, int>> seen;
  for (const Object3dObservation& o : observations) {
    const std::string row = o.source_row > 0 ? "row " + std::to_string(o.source_row) + ": " : "";
    if (o.camera < 0 || o.camera >= static_cast<int>(cameras.size()) || o.view < 0 ||
        o.view >= static_cast<int>(views.size()) || o.point < 0 ||
        o.point >= static_cast<int>(points.size())) {
      return InvalidArgument(row + "an index is out of range");
    }
    if (!o.uv.allFinite()) return InvalidArgument(row + "the pixel is not finite");
    if (!seen.insert({o.camera, o.view, o.point}).second) {
      return InvalidArgument(row + "camera '" + cameras[o.camera].id + "' sees point '" +
                             point_names[o.point] + "' twice in view " +
                             std::to_string(views[o.view]));
    }
  }
  return Status::Ok();
}

Status Object3dOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(dlt.Check());
  PLUMB_RETURN_IF_ERROR(bundle.Check());
  PLUMB_RETURN_IF_ERROR(DistortionSelectionOptions{distortion_test_level}.Check());
  if (!(max_relative_focal_stddev > 0.0)) {
    return InvalidArgument("max_relative_focal_stddev must be > 0");
  }
  return Status::Ok();
}

StatusOr<Object3dResult> CalibrateObject3d(const Object3dInput& input,
                                           const Object3dOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  PLUMB_RETURN_IF_ERROR(input.Check());
  const Groups groups = GroupObservations(input);
  StatusOr<LinearStart> start = LinearStarts(input, groups, options);
  if (!start.ok()) return start.status();
  StatusOr<TargetBundleProblem> problem = BuildProblem(input, *start, options);
  if (!problem.ok()) return problem.status();
  Object3dResult r;
  r.cameras = start->cameras;
  for (const auto& [key, cv] : groups) ++r.cameras[key.first].num_views;
  StatusOr<TargetModelChoice> model = ChooseTargetModel(
      *problem, options.estimate_distortion, options.select_distortion,
      options.distortion_test_level, options.refine, options.bundle, kNoRefineMessage);
  if (!model.ok()) return model.status();
  const TargetModelFit& accepted = model->fit;
  r.distortion_selection = model->selection;
  FillResult(input, accepted, &r);
  if (r.summary.success && options.compute_covariance) {
    FillCovariance(input, accepted.problem, options, &r);
  }
  if (r.summary.success) {
    r.summary.message = std::to_string(input.cameras.size()) + " camera(s), " +
                        std::to_string(input.views.size()) + " view(s), " +
                        std::to_string(input.observations.size()) + " points, rms " +
                        fmt::format("{:.3g}", r.rms_px) + " px, distortion " + r.distortion_model;
  }
  PLUMB_LOG(kInfo, kLogCategory) << r.summary.message;
  return r;
}

Calibration MakeObject3dCalibration(const Object3dInput& input, const Object3dResult& r) {
  Calibration calib = NewCalibration();
  std::vector<std::vector<Eigen::Vector2d>> points(input.cameras.size());
  for (const Object3dObservation& o : input.observations) points[o.camera].push_back(o.uv);
  for (size_t c = 0; c < input.cameras.size(); ++c) {
    const Object3dCameraResult& cr = r.cameras[c];
    CameraCalibration cam;
    cam.camera = input.cameras[c];
    cam.intrinsics = cr.intrinsics;
    cam.cam_from_world = cr.cam_from_world;
    cam.intrinsics_stddev = cr.covariance.intrinsics_stddev;
    cam.distortion_stddev = cr.covariance.distortion_stddev;
    cam.pose_covariance = cr.pose_covariance;
    cam.calibrated = r.summary.success;
    cam.rms_px = cr.rms_px;
    cam.num_observations = cr.num_observations;
    cam.num_instants = cr.num_views;
    cam.coverage = ImageCoverage(points[c], cam.camera.width, cam.camera.height);
    cam.distortion_model = r.distortion_model;
    cam.distortion_selection = r.distortion_selection;
    calib.cameras.push_back(cam);
  }
  calib.world_frame = "3D target: the target's surveyed frame in view " +
                      std::to_string(input.views.front()) + " (metres)";
  calib.rms_px = r.rms_px;
  calib.bead_spacing_error_pct = kNaN;
  calib.bead_spacing_error_mm = kNaN;
  calib.num_instants = static_cast<int>(input.views.size());
  calib.num_observations = static_cast<int>(input.observations.size());
  calib.success = r.summary.success;
  calib.message = r.summary.message;
  calib.warnings = r.warnings;
  return calib;
}

}  // namespace plumb
