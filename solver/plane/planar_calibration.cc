// SPDX-License-Identifier: Apache-2.0
// Plane-based calibration (seed section 2.4): homographies, closed form, extrinsics, linear
// distortion, ML refinement, covariance.
#include "solver/plane/planar_calibration.h"

#include <fmt/format.h>

#include <Eigen/LU>
#include <cmath>
#include <cstdio>
#include <limits>
#include <set>
#include <sstream>

#include "solver/calibrate.h"
#include "solver/logging.h"
#include "solver/math/geometry.h"
#include "solver/zhang1d/zhang1d.h"

namespace plumb {
namespace {

constexpr char kNoRefineMessage[] = "closed form and linear distortion (no refinement)";

constexpr const char* kLogCategory = "plane";
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadToDeg = 57.29577951308232;

// Homographies of the usable views (>= 4 points that determine one).
struct ViewHomographies {
  std::vector<int> views;  // Input view indices.
  std::vector<Eigen::Matrix3d> h;
};

ViewHomographies EstimateViewHomographies(const PlanarInput& input,
                                          const PlanarCalibrationOptions& options,
                                          PlanarCalibrationResult* result) {
  ViewHomographies out;
  for (size_t v = 0; v < input.views.size(); ++v) {
    const PlanarView& view = input.views[v];
    std::vector<Eigen::Vector2d> board;
    for (int id : view.point_ids) board.push_back(input.board_points[id]);
    StatusOr<HomographyResult> h = EstimateHomography(board, view.uv, options.homography);
    if (!h.ok()) {
      result->skipped.push_back(view.name + ": " + h.status().message());
      continue;
    }
    result->homographies[v] = h->image_from_board;
    out.views.push_back(static_cast<int>(v));
    out.h.push_back(h->image_from_board);
  }
  return out;
}

// A camera any real lens is within a factor of a few of, for the parallel-view test.
Eigen::Matrix3d NominalCamera(const PlanarInput& input) {
  double w = input.camera.width, h = input.camera.height;
  if (w <= 0 || h <= 0) {
    Eigen::Vector2d lo = Eigen::Vector2d::Constant(1e300), hi = -lo;
    for (const PlanarView& v : input.views) {
      for (const auto& p : v.uv) {
        lo = lo.cwiseMin(p);
        hi = hi.cwiseMax(p);
      }
    }
    w = std::max(1.0, hi.x() - lo.x());
    h = std::max(1.0, hi.y() - lo.y());
  }
  const double f = std::hypot(w, h);
  Eigen::Matrix3d k;
  k << f, 0, 0.5 * (w - 1), 0, f, 0.5 * (h - 1), 0, 0, 1;
  return k;
}

Eigen::Matrix3d ImageNormalization(const PlanarInput& input, const ViewHomographies& vh) {
  std::vector<Eigen::Vector2d> all;
  for (int v : vh.views) all.insert(all.end(), input.views[v].uv.begin(), input.views[v].uv.end());
  return NormalizingSimilarity2d(all);
}

// The problem of (2.29): one camera (the gauge, at the identity) and a placement per used view.
TargetBundleProblem BuildProblem(const PlanarInput& input, const std::vector<int>& views,
                                 const CameraIntrinsics& camera,
                                 const std::vector<Rigid3d>& cam_from_board, bool fix_skew,
                                 const DistortionSet& estimate) {
  TargetBundleProblem p;
  for (const Eigen::Vector2d& b : input.board_points) {
    p.target_points.emplace_back(b.x(), b.y(), 0.0);
  }
  TargetCamera cam;
  cam.intrinsics = camera;
  cam.pose_fixed = true;
  cam.fix_skew = fix_skew;
  cam.estimate = estimate;
  if (fix_skew) cam.intrinsics.skew = 0.0;
  for (int d = 0; d < kNumDistortionParams; ++d) {
    if (!estimate[d]) cam.intrinsics.dist[d] = 0.0;
  }
  p.cameras.push_back(cam);
  for (size_t i = 0; i < views.size(); ++i) {
    p.ref_from_target.push_back(cam_from_board[i]);
    p.placement_fixed.push_back(false);
    const PlanarView& view = input.views[views[i]];
    for (size_t k = 0; k < view.point_ids.size(); ++k) {
      p.observations.push_back({0, static_cast<int>(i), view.point_ids[k], view.uv[k]});
    }
  }
  return p;
}

void FillCovariance(const TargetBundleProblem& problem, const PlanarCalibrationOptions& options,
                    PlanarCalibrationResult* r) {
  r->covariance = IntrinsicsCovariance();
  if (!options.compute_covariance) return;
  StatusOr<TargetCovariance> cov = ComputeTargetCovariance(problem);
  if (!cov.ok()) {
    r->summary.success = false;
    r->summary.message = "the views do not determine the camera: " + cov.status().message();
    return;
  }
  r->covariance = cov->cameras[0];
  const double rel = r->covariance.RelativeFocalStddev(r->intrinsics);
  if (rel > options.max_relative_focal_stddev) {
    r->summary.success = false;
    r->summary.message = "the views determine the focal length only to " +
                         fmt::format("{:.3g}", 100.0 * rel) + " % (limit " +
                         fmt::format("{:.3g}", 100.0 * options.max_relative_focal_stddev) +
                         " %): tilt the board more and fill the image";
  }
}

// Copies the state of the accepted fit into the result.
void FillFromFit(const PlanarInput& input, const std::vector<int>& views, const TargetModelFit& fit,
                 PlanarCalibrationResult* r) {
  const TargetBundleProblem& p = fit.problem;
  r->intrinsics = p.cameras[0].intrinsics;
  r->estimated_distortion = p.cameras[0].estimate;
  r->distortion_model = DistortionModelName(r->estimated_distortion);
  const TargetResiduals res = ComputeTargetResiduals(p);
  for (size_t i = 0; i < views.size(); ++i) {
    r->cam_from_board[views[i]] = p.ref_from_target[i];
    r->view_rms_px[views[i]] = res.placement_rms_px[i];
  }
  r->rms_px = res.rms_px;
  r->sigma_px = EstimateNoiseSigma(p);
  r->num_observations = res.num_observations;
  r->summary.success = fit.summary.success;
  r->summary.iterations = fit.summary.iterations;
  r->summary.initial_cost = fit.summary.initial_cost;
  r->summary.final_cost = fit.summary.final_cost;
  r->summary.message = fit.summary.message;
  (void)input;
}

// The closed form with the views' homographies; the skew held for two views.
StatusOr<PlanarClosedForm> ClosedForm(const PlanarInput& input, const ViewHomographies& vh,
                                      const PlanarCalibrationOptions& options, bool fix_skew) {
  StatusOr<PlanarClosedForm> cf = ClosedFormFromHomographies(
      vh.h, fix_skew, ImageNormalization(input, vh), options.min_conic_singular_ratio);
  if (!cf.ok() && !fix_skew) {
    // A noisy V can make the five-parameter conic imaginary while the skewless one is real.
    StatusOr<PlanarClosedForm> skewless = ClosedFormFromHomographies(
        vh.h, true, ImageNormalization(input, vh), options.min_conic_singular_ratio);
    if (skewless.ok()) return skewless;
  }
  return cf;
}

Status CheckViewCount(const PlanarInput& input, const ViewHomographies& vh,
                      const PlanarCalibrationResult& r) {
  if (vh.views.size() >= 2) return Status::Ok();
  std::string why;
  for (const std::string& s : r.skipped) why += "; " + s;
  return FailedPrecondition("camera '" + input.camera.id + "': " + std::to_string(vh.views.size()) +
                            " usable view(s) of " + std::to_string(input.views.size()) +
                            ", plane-based calibration needs at least 2 (2.4.4)" + why);
}

Status CheckNotParallel(const PlanarInput& input, const ViewHomographies& vh,
                        const PlanarCalibrationOptions& options, PlanarCalibrationResult* r) {
  r->view_angle_spread_deg = ViewAngleSpreadDeg(vh.h, NominalCamera(input));
  if (r->view_angle_spread_deg >= options.min_view_angle_deg) return Status::Ok();
  return FailedPrecondition(
      "camera '" + input.camera.id + "': the board is parallel in all " +
      std::to_string(vh.views.size()) +
      " usable views (largest angle between two board "
      "orientations " +
      fmt::format("{:.3g}", r->view_angle_spread_deg) + " deg, needs " +
      fmt::format("{:.3g}", options.min_view_angle_deg) +
      " deg): parallel planes give the same constraints on the intrinsics, the degenerate "
      "configuration of section 2.4.3; tilt the board in different directions");
}

}  // namespace

Status PlanarInput::Check() const {
  for (size_t i = 0; i < board_points.size(); ++i) {
    if (!board_points[i].allFinite()) {
      return InvalidArgument("board point " + std::to_string(i) + " is not finite");
    }
  }
  if (board_points.size() < 4) {
    return InvalidArgument("the board has " + std::to_string(board_points.size()) +
                           " points, at least 4 are needed");
  }
  for (const PlanarView& v : views) {
    if (v.point_ids.size() != v.uv.size()) {
      return InvalidArgument("view '" + v.name + "': point_ids and uv differ in length");
    }
    std::set<int> seen;
    for (size_t k = 0; k < v.point_ids.size(); ++k) {
      const int id = v.point_ids[k];
      if (id < 0 || id >= static_cast<int>(board_points.size())) {
        return InvalidArgument("view '" + v.name + "': point id " + std::to_string(id) +
                               " is not on the board");
      }
      if (!seen.insert(id).second) {
        return InvalidArgument("view '" + v.name + "': point id " + std::to_string(id) +
                               " appears twice");
      }
      if (!v.uv[k].allFinite()) {
        return InvalidArgument("view '" + v.name + "': point " + std::to_string(id) +
                               " has a non-finite pixel");
      }
    }
  }
  return Status::Ok();
}

Status PlanarCalibrationOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(homography.Check());
  PLUMB_RETURN_IF_ERROR(bundle.Check());
  PLUMB_RETURN_IF_ERROR(DistortionSelectionOptions{distortion_test_level}.Check());
  if (!(min_view_angle_deg >= 0.0 && min_view_angle_deg < 90.0)) {
    return InvalidArgument("min_view_angle_deg must be in [0, 90)");
  }
  if (!(min_conic_singular_ratio >= 0.0 && min_conic_singular_ratio < 1.0)) {
    return InvalidArgument("min_conic_singular_ratio must be in [0, 1)");
  }
  if (!(max_relative_focal_stddev > 0.0)) {
    return InvalidArgument("max_relative_focal_stddev must be > 0");
  }
  return Status::Ok();
}

Eigen::Matrix<double, 6, 1> ConicConstraint(const Eigen::Matrix3d& h, int i, int j) {
  const Eigen::Vector3d hi = h.col(i), hj = h.col(j);
  Eigen::Matrix<double, 6, 1> v;
  v << hi(0) * hj(0), hi(0) * hj(1) + hi(1) * hj(0), hi(1) * hj(1), hi(2) * hj(0) + hi(0) * hj(2),
      hi(2) * hj(1) + hi(1) * hj(2), hi(2) * hj(2);
  return v;
}

StatusOr<PlanarClosedForm> ClosedFormFromHomographies(
    const std::vector<Eigen::Matrix3d>& homographies, bool zero_skew,
    const Eigen::Matrix3d& image_normalization, double min_singular_ratio) {
  const int n = static_cast<int>(homographies.size());
  if (n < 2) return FailedPrecondition("the closed form needs at least 2 homographies");
  if (n == 2) zero_skew = true;
  // (2.25) for each view, on normalized image coordinates; B12 dropped when the skew is 0.
  const int unknowns = zero_skew ? 5 : 6;
  Eigen::MatrixXd v(2 * n, unknowns);
  for (int i = 0; i < n; ++i) {
    Eigen::Matrix3d h = image_normalization * homographies[i];
    h /= h.norm();
    const Eigen::Matrix<double, 6, 1> v12 = ConicConstraint(h, 0, 1);
    const Eigen::Matrix<double, 6, 1> d = ConicConstraint(h, 0, 0) - ConicConstraint(h, 1, 1);
    for (int c = 0, k = 0; c < 6; ++c) {
      if (zero_skew && c == 1) continue;
      v(2 * i, k) = v12(c);
      v(2 * i + 1, k) = d(c);
      ++k;
    }
  }
  const NullVector nv = SmallestRightSingularVector(v);
  PlanarClosedForm out;
  out.singular_values = nv.relative_singular_values;
  if (!(nv.relative_singular_values(unknowns - 2) > min_singular_ratio)) {
    return FailedPrecondition(
        "the homographies do not determine the image of the absolute conic (V of (2.26) has "
        "a second null direction, relative singular value " +
        fmt::format("{:.4g}", nv.relative_singular_values(unknowns - 2)) +
        "): the views are too similar");
  }
  Eigen::Matrix<double, 6, 1> b = Eigen::Matrix<double, 6, 1>::Zero();
  for (int c = 0, k = 0; c < 6; ++c) {
    if (zero_skew && c == 1) continue;
    b(c) = nv.x(k++);
  }
  if (b(0) < 0.0) b = -b;  // B = lambda A^-T A^-1 with lambda > 0 has B11 > 0.
  // b = lambda [B11 .. B33]: the extraction of the 1D path with z^2 = lambda.
  StatusOr<CameraIntrinsics> kn = IntrinsicsFromConicVector(b, nullptr);
  if (!kn.ok()) {
    return FailedPrecondition(
        "the closed form is not real: B of (2.21) from V b = 0 is not positive definite (too "
        "much noise for the views' spread of orientations)");
  }
  const Eigen::Matrix3d k = image_normalization.inverse() * kn->K();
  out.intrinsics = CameraIntrinsics::FromK(k / k(2, 2));
  if (zero_skew) out.intrinsics.skew = 0.0;
  return out;
}

Rigid3d PoseFromHomography(const Eigen::Matrix3d& intrinsics_matrix, const Eigen::Matrix3d& h) {
  const Eigen::Matrix3d m = intrinsics_matrix.inverse() * h;
  double lambda = 2.0 / (m.col(0).norm() + m.col(1).norm());
  if (lambda * m(2, 2) < 0.0) lambda = -lambda;  // The board origin in front of the camera.
  const Eigen::Vector3d r1 = lambda * m.col(0), r2 = lambda * m.col(1);
  Eigen::Matrix3d r;
  r << r1, r2, r1.cross(r2);
  const Eigen::Matrix3d rot = NearestRotation(r);
  return Rigid3d(Eigen::Quaterniond(rot).normalized(), lambda * m.col(2));
}

double ViewAngleSpreadDeg(const std::vector<Eigen::Matrix3d>& homographies,
                          const Eigen::Matrix3d& intrinsics_matrix) {
  // The board normal r3 = r1 x r2 is parallel to A^T (h1 x h2).
  std::vector<Eigen::Vector3d> normals;
  normals.reserve(homographies.size());
  for (const Eigen::Matrix3d& h : homographies) {
    normals.push_back((intrinsics_matrix.transpose() * h.col(0).cross(h.col(1))).normalized());
  }
  double largest = 0.0;
  for (size_t a = 0; a < normals.size(); ++a) {
    for (size_t b = a + 1; b < normals.size(); ++b) {
      const double c = std::min(1.0, std::abs(normals[a].dot(normals[b])));
      const double s = normals[a].cross(normals[b]).norm();
      largest = std::max(largest, std::atan2(s, c) * kRadToDeg);
    }
  }
  return largest;
}

StatusOr<PlanarCalibrationResult> CalibratePlanar(const PlanarInput& input,
                                                  const PlanarCalibrationOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  PLUMB_RETURN_IF_ERROR(input.Check());
  PlanarCalibrationResult r;
  const size_t nv = input.views.size();
  r.used.assign(nv, false);
  r.cam_from_board.assign(nv, Rigid3d());
  r.view_rms_px.assign(nv, kNaN);
  r.homographies.assign(nv, Eigen::Matrix3d::Zero());
  const ViewHomographies vh = EstimateViewHomographies(input, options, &r);
  PLUMB_RETURN_IF_ERROR(CheckViewCount(input, vh, r));
  PLUMB_RETURN_IF_ERROR(CheckNotParallel(input, vh, options, &r));
  const bool fix_skew = options.fix_skew || vh.views.size() == 2;
  if (fix_skew && !options.fix_skew) {
    r.warnings.push_back("two views: the skew is held at 0 (2.26 with n = 2)");
  }
  StatusOr<PlanarClosedForm> cf = ClosedForm(input, vh, options, fix_skew);
  if (!cf.ok()) return cf.status().WithContext("camera '" + input.camera.id + "'");
  r.closed_form = cf->intrinsics;
  r.conic_singular_values = cf->singular_values;
  r.view_angle_spread_deg = ViewAngleSpreadDeg(vh.h, r.closed_form.K());
  for (int v : vh.views) r.used[v] = true;
  r.num_views = static_cast<int>(vh.views.size());
  std::vector<Rigid3d> poses;
  for (const Eigen::Matrix3d& h : vh.h) poses.push_back(PoseFromHomography(r.closed_form.K(), h));
  const TargetBundleProblem start =
      BuildProblem(input, vh.views, r.closed_form, poses, fix_skew, DistortionSet{});

  StatusOr<TargetModelChoice> model = ChooseTargetModel(
      start, options.estimate_distortion, options.select_distortion, options.distortion_test_level,
      options.refine, options.bundle, kNoRefineMessage);
  if (!model.ok()) return model.status().WithContext("camera '" + input.camera.id + "'");
  const TargetModelFit& accepted = model->fit;
  r.distortion_selection = model->selection;
  r.distortion_candidates = model->candidates;
  FillFromFit(input, vh.views, accepted, &r);
  if (r.summary.success) FillCovariance(accepted.problem, options, &r);
  if (r.summary.success) {
    r.summary.message = std::to_string(r.num_views) + " views, " +
                        std::to_string(r.num_observations) + " points, rms " +
                        fmt::format("{:.3g}", r.rms_px) + " px, distortion " + r.distortion_model +
                        ": " + r.intrinsics.ToString();
  }
  for (const std::string& s : r.skipped) r.warnings.push_back("view skipped: " + s);
  PLUMB_LOG(kInfo, kLogCategory) << "camera '" << input.camera.id << "': " << r.summary.message;
  return r;
}

Calibration MakePlanarCalibration(const PlanarInput& input, const PlanarCalibrationResult& r) {
  Calibration calib = NewCalibration();
  CameraCalibration cam;
  cam.camera = input.camera;
  cam.intrinsics = r.intrinsics;
  cam.cam_from_world = Rigid3d();
  cam.intrinsics_stddev = r.covariance.intrinsics_stddev;
  cam.distortion_stddev = r.covariance.distortion_stddev;
  cam.calibrated = r.summary.success;
  cam.rms_px = r.rms_px;
  cam.num_observations = r.num_observations;
  cam.num_instants = r.num_views;
  std::vector<Eigen::Vector2d> points;
  for (size_t v = 0; v < input.views.size(); ++v) {
    if (r.used[v]) points.insert(points.end(), input.views[v].uv.begin(), input.views[v].uv.end());
  }
  cam.coverage = ImageCoverage(points, input.camera.width, input.camera.height);
  cam.warnings = r.warnings;
  if (cam.coverage < 0.25) {
    cam.warnings.push_back("the board covers only " +
                           std::to_string(static_cast<int>(std::lround(100.0 * cam.coverage))) +
                           " % of the image: the distortion and the principal point are poorly "
                           "observed outside that area");
  }
  cam.distortion_model = r.distortion_model;
  cam.distortion_selection = r.distortion_selection;
  calib.cameras.push_back(cam);
  calib.world_frame = "single camera, plane-based calibration: the frame of camera '" +
                      input.camera.id +
                      "' (origin at its optical centre, x right, y down, z along the optical "
                      "axis, metres)";
  calib.rms_px = r.rms_px;
  calib.bead_spacing_error_pct = kNaN;
  calib.bead_spacing_error_mm = kNaN;
  calib.num_instants = r.num_views;
  calib.num_observations = r.num_observations;
  calib.success = r.summary.success;
  calib.message = "camera '" + input.camera.id + "': " + r.summary.message;
  for (const std::string& w : cam.warnings) {
    calib.warnings.push_back("camera '" + input.camera.id + "': " + w);
  }
  return calib;
}

}  // namespace plumb
