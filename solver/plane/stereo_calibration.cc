// SPDX-License-Identifier: Apache-2.0
// Stereo calibration from a planar board (2.30): independent starts, relative pose, joint
// refinement, covariance.
#include "solver/plane/stereo_calibration.h"

#include <fmt/format.h>

#include <cmath>
#include <limits>
#include <sstream>

#include "solver/calibrate.h"
#include "solver/logging.h"
#include "solver/math/geometry.h"

namespace plumb {
namespace {

constexpr const char* kLogCategory = "stereo";
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr double kRadToDeg = 57.29577951308232;

PlanarInput SingleInput(const StereoInput& in, bool left) {
  PlanarInput p;
  p.camera = left ? in.left : in.right;
  p.board_points = in.board_points;
  p.views = left ? in.left_views : in.right_views;
  return p;
}

StatusOr<PlanarCalibrationResult> CalibrateAlone(const StereoInput& in, bool left,
                                                 const StereoCalibrationOptions& options) {
  const PlanarInput single = SingleInput(in, left);
  StatusOr<PlanarCalibrationResult> r = CalibratePlanar(single, options.planar);
  if (!r.ok()) return r.status();
  if (!r->summary.success) {
    return FailedPrecondition("camera '" + single.camera.id +
                              "' cannot be calibrated alone: " + r->summary.message);
  }
  return r;
}

// The pairs both cameras used, those whose relative rotation agrees with the consensus.
struct PairSelection {
  std::vector<int> both;
  std::vector<int> rejected;
  Rigid3d right_from_left;
};

PairSelection SelectPairs(const StereoCalibrationResult& r,
                          const StereoCalibrationOptions& options) {
  PairSelection sel;
  const size_t n = std::min(r.left_alone.used.size(), r.right_alone.used.size());
  std::vector<int> candidates;
  for (size_t i = 0; i < n; ++i) {
    if (r.left_alone.used[i] && r.right_alone.used[i]) candidates.push_back(static_cast<int>(i));
  }
  // The consensus: the pair whose relative rotation agrees with the most others.
  auto relative = [&](int i) {
    return r.right_alone.cam_from_board[i].rotation *
           r.left_alone.cam_from_board[i].rotation.conjugate();
  };
  if (candidates.empty()) return sel;
  const double limit = options.max_pair_rotation_disagreement_deg / kRadToDeg;
  int best = -1, best_votes = -1;
  for (int i : candidates) {
    int votes = 0;
    for (int j : candidates) votes += relative(i).angularDistance(relative(j)) <= limit ? 1 : 0;
    if (votes > best_votes) {
      best_votes = votes;
      best = i;
    }
  }
  for (int i : candidates) {
    (relative(best).angularDistance(relative(i)) <= limit ? sel.both : sel.rejected).push_back(i);
  }
  std::vector<Rigid3d> lp, rp;
  for (int i : sel.both) {
    lp.push_back(r.left_alone.cam_from_board[i]);
    rp.push_back(r.right_alone.cam_from_board[i]);
  }
  sel.right_from_left = RelativePoseFromViews(lp, rp);
  return sel;
}

// The problem of (2.30): left camera = gauge, right camera posed by R_s, t_s, one board pose per
// pair that either camera saw.
TargetBundleProblem BuildProblem(const StereoInput& in, const StereoCalibrationResult& r,
                                 const PairSelection& sel, bool fix_skew,
                                 std::vector<int>* placement_of_pair) {
  TargetBundleProblem p;
  for (const auto& b : in.board_points) p.target_points.emplace_back(b.x(), b.y(), 0.0);
  TargetCamera left, right;
  left.intrinsics = r.left_alone.intrinsics;
  left.pose_fixed = true;
  left.fix_skew = fix_skew;
  left.estimate = r.left_alone.estimated_distortion;
  right.intrinsics = r.right_alone.intrinsics;
  right.cam_from_ref = sel.right_from_left;
  right.fix_skew = fix_skew;
  right.estimate = r.right_alone.estimated_distortion;
  p.cameras = {left, right};
  std::vector<bool> right_ok(in.right_views.size(), false);
  for (size_t i = 0; i < right_ok.size(); ++i) right_ok[i] = r.right_alone.used[i];
  for (int i : sel.rejected) right_ok[i] = false;
  placement_of_pair->assign(in.left_views.size(), -1);
  for (size_t i = 0; i < in.left_views.size(); ++i) {
    const bool l = r.left_alone.used[i], rr = right_ok[i];
    if (!l && !rr) continue;
    const int place = static_cast<int>(p.ref_from_target.size());
    (*placement_of_pair)[i] = place;
    p.ref_from_target.push_back(l ? r.left_alone.cam_from_board[i]
                                  : sel.right_from_left.Inverse() *
                                        r.right_alone.cam_from_board[i]);
    p.placement_fixed.push_back(false);
    for (int cam = 0; cam < 2; ++cam) {
      if (cam == 0 ? !l : !rr) continue;
      const PlanarView& v = cam == 0 ? in.left_views[i] : in.right_views[i];
      for (size_t k = 0; k < v.point_ids.size(); ++k) {
        p.observations.push_back({cam, place, v.point_ids[k], v.uv[k]});
      }
    }
  }
  return p;
}

void FillCovariance(const TargetBundleProblem& p, StereoCalibrationResult* r) {
  StatusOr<TargetCovariance> cov = ComputeTargetCovariance(p);
  if (!cov.ok()) {
    r->summary.success = false;
    r->summary.message = "the views do not determine the stereo pair: " + cov.status().message();
    return;
  }
  r->left_covariance = cov->cameras[0];
  r->right_covariance = cov->cameras[1];
  r->right_from_left_covariance = cov->pose_covariance[1];
  const Eigen::Vector3d t = r->right_from_left.translation;
  const Eigen::Vector3d j = t / t.norm();
  r->baseline_stddev_m =
      std::sqrt(std::max(0.0, j.dot(r->right_from_left_covariance.bottomRightCorner<3, 3>() * j)));
}

}  // namespace

Status StereoInput::Check() const {
  if (left_views.size() != right_views.size()) {
    return InvalidArgument("stereo: " + std::to_string(left_views.size()) + " left views but " +
                           std::to_string(right_views.size()) +
                           " right views: the views are paired by order");
  }
  if (left.id == right.id) {
    return InvalidArgument("stereo: both cameras are named '" + left.id + "'");
  }
  PLUMB_RETURN_IF_ERROR(SingleInput(*this, true).Check().WithContext("camera '" + left.id + "'"));
  return SingleInput(*this, false).Check().WithContext("camera '" + right.id + "'");
}

Status StereoCalibrationOptions::Check() const {
  PLUMB_RETURN_IF_ERROR(planar.Check());
  PLUMB_RETURN_IF_ERROR(bundle.Check());
  if (!(max_pair_rotation_disagreement_deg > 0.0)) {
    return InvalidArgument("max_pair_rotation_disagreement_deg must be > 0");
  }
  return Status::Ok();
}

Rigid3d RelativePoseFromViews(const std::vector<Rigid3d>& left_from_board,
                              const std::vector<Rigid3d>& right_from_board) {
  Eigen::Matrix3d sum = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < left_from_board.size(); ++i) {
    sum += right_from_board[i].RotationMatrix() * left_from_board[i].RotationMatrix().transpose();
  }
  const Eigen::Matrix3d rs = NearestRotation(sum);
  Eigen::Vector3d ts = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < left_from_board.size(); ++i) {
    ts += right_from_board[i].translation - rs * left_from_board[i].translation;
  }
  if (!left_from_board.empty()) ts /= static_cast<double>(left_from_board.size());
  return Rigid3d(Eigen::Quaterniond(rs).normalized(), ts);
}

StatusOr<StereoCalibrationResult> CalibrateStereo(const StereoInput& input,
                                                  const StereoCalibrationOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  PLUMB_RETURN_IF_ERROR(input.Check());
  StereoCalibrationResult r;
  StatusOr<PlanarCalibrationResult> left = CalibrateAlone(input, true, options);
  if (!left.ok()) return left.status();
  StatusOr<PlanarCalibrationResult> right = CalibrateAlone(input, false, options);
  if (!right.ok()) return right.status();
  r.left_alone = std::move(*left);
  r.right_alone = std::move(*right);
  const PairSelection sel = SelectPairs(r, options);
  if (sel.both.empty()) {
    return FailedPrecondition("stereo: no pair shows the board to both '" + input.left.id +
                              "' and '" + input.right.id + "': the relative pose is unknown");
  }
  for (int i : sel.rejected) {
    r.warnings.push_back("pair " + std::to_string(i) + " (" + input.right_views[i].name +
                         "): its relative rotation disagrees with the other pairs by more than " +
                         fmt::format("{:.3g}", options.max_pair_rotation_disagreement_deg) +
                         " deg (corner order?): right view left out");
  }
  r.num_pairs_both = static_cast<int>(sel.both.size());
  const bool fix_skew =
      options.planar.fix_skew || r.left_alone.num_views == 2 || r.right_alone.num_views == 2;
  std::vector<int> placement_of_pair;
  TargetBundleProblem problem = BuildProblem(input, r, sel, fix_skew, &placement_of_pair);
  StatusOr<TargetBundleSummary> s = RefineTargetBundle(&problem, options.bundle);
  if (!s.ok()) return s.status();
  r.summary.success = s->success;
  r.summary.iterations = s->iterations;
  r.summary.initial_cost = s->initial_cost;
  r.summary.final_cost = s->final_cost;
  r.summary.message = s->message;
  r.left = problem.cameras[0].intrinsics;
  r.right = problem.cameras[1].intrinsics;
  r.right_from_left = problem.cameras[1].cam_from_ref;
  r.baseline_m = r.right_from_left.translation.norm();
  r.left_from_board.assign(input.left_views.size(), Rigid3d());
  for (size_t i = 0; i < placement_of_pair.size(); ++i) {
    if (placement_of_pair[i] >= 0) {
      r.left_from_board[i] = problem.ref_from_target[placement_of_pair[i]];
    }
  }
  const TargetResiduals res = ComputeTargetResiduals(problem);
  r.rms_px = res.rms_px;
  r.left_rms_px = res.camera_rms_px[0];
  r.right_rms_px = res.camera_rms_px[1];
  r.sigma_px = EstimateNoiseSigma(problem);
  for (const TargetObservation& o : problem.observations) {
    (o.camera == 0 ? r.left_observations : r.right_observations) += 1;
  }
  r.baseline_stddev_m = kNaN;
  if (r.summary.success && options.compute_covariance) FillCovariance(problem, &r);
  if (r.summary.success) {
    r.summary.message = std::to_string(r.num_pairs_both) + " pairs seen by both, rms " +
                        fmt::format("{:.3g}", r.rms_px) + " px, baseline " +
                        fmt::format("{:.6g}", r.baseline_m) + " m";
  }
  PLUMB_LOG(kInfo, kLogCategory) << r.summary.message;
  return r;
}

Calibration MakeStereoCalibration(const StereoInput& input, const StereoCalibrationResult& r) {
  Calibration calib = NewCalibration();
  auto camera = [&](bool left) {
    CameraCalibration c;
    const PlanarCalibrationResult& alone = left ? r.left_alone : r.right_alone;
    const std::vector<PlanarView>& views = left ? input.left_views : input.right_views;
    c.camera = left ? input.left : input.right;
    c.intrinsics = left ? r.left : r.right;
    c.cam_from_world = left ? Rigid3d() : r.right_from_left;
    const IntrinsicsCovariance& covariance = left ? r.left_covariance : r.right_covariance;
    c.intrinsics_stddev = covariance.intrinsics_stddev;
    c.distortion_stddev = covariance.distortion_stddev;
    if (!left) c.pose_covariance = r.right_from_left_covariance;
    c.calibrated = r.summary.success;
    c.rms_px = left ? r.left_rms_px : r.right_rms_px;
    c.num_observations = left ? r.left_observations : r.right_observations;
    c.num_instants = alone.num_views;
    std::vector<Eigen::Vector2d> points;
    for (size_t v = 0; v < views.size(); ++v) {
      if (alone.used[v]) points.insert(points.end(), views[v].uv.begin(), views[v].uv.end());
    }
    c.coverage = ImageCoverage(points, c.camera.width, c.camera.height);
    c.warnings = alone.warnings;
    c.distortion_model = alone.distortion_model;
    c.distortion_selection = alone.distortion_selection;
    return c;
  };
  calib.cameras = {camera(true), camera(false)};
  calib.world_frame = "stereo pair: the frame of camera '" + input.left.id +
                      "' (origin at its optical centre, x right, y down, z along the optical "
                      "axis, metres)";
  calib.rms_px = r.rms_px;
  calib.bead_spacing_error_pct = kNaN;
  calib.bead_spacing_error_mm = kNaN;
  calib.num_instants = static_cast<int>(input.left_views.size());
  calib.num_observations = r.left_observations + r.right_observations;
  calib.success = r.summary.success;
  calib.message = r.summary.message;
  calib.warnings = r.warnings;
  for (const CameraCalibration& c : calib.cameras) {
    for (const std::string& w : c.warnings) {
      calib.warnings.push_back("camera '" + c.camera.id + "': " + w);
    }
  }
  return calib;
}

}  // namespace plumb
