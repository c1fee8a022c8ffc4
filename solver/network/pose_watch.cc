// SPDX-License-Identifier: Apache-2.0
// Bumped-camera detection on the beads tracked after a calibration, and the repair of the pose.
#include "solver/network/pose_watch.h"

#include <ceres/ceres.h>
#include <fmt/format.h>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>

#include "solver/math/constants.h"
#include "solver/math/statistics.h"

namespace plumb {
namespace {

// Reprojection of a fixed world point into the camera being repaired, whitened by the noise.
struct AnchoredPointCost {
  AnchoredPointCost(const CameraIntrinsics& intrinsics, const Eigen::Vector3d& point,
                    const Eigen::Vector2d& uv, double sigma)
      : params(intrinsics.IntrinsicParams()),
        dist(intrinsics.dist),
        point(point),
        uv(uv),
        inv_sigma(1.0 / sigma) {}

  template <typename T>
  bool operator()(const T* rotation, const T* translation, T* residual) const {
    const Eigen::Map<const Eigen::Quaternion<T>> q(rotation);
    const Eigen::Matrix<T, 3, 1> x =
        q * point.cast<T>() + Eigen::Map<const Eigen::Matrix<T, 3, 1>>(translation);
    if (x[2] <= T(0)) return false;
    T in[kNumIntrinsicParams];
    T d[kNumDistortionParams];
    for (int k = 0; k < kNumIntrinsicParams; ++k) in[k] = T(params[k]);
    for (int k = 0; k < kNumDistortionParams; ++k) d[k] = T(dist[k]);
    T pixel[2];
    ProjectToPixel(in, d, x.data(), pixel);
    residual[0] = (pixel[0] - T(uv.x())) * T(inv_sigma);
    residual[1] = (pixel[1] - T(uv.y())) * T(inv_sigma);
    return true;
  }

  std::array<double, kNumIntrinsicParams> params;
  std::array<double, kNumDistortionParams> dist;
  Eigen::Vector3d point;
  Eigen::Vector2d uv;
  double inv_sigma;
};

// Robust sigma of 2D residuals about their median (per coordinate, pooled).
double RobustSigma(const std::vector<Eigen::Vector2d>& r, const Eigen::Vector2d& median) {
  std::vector<double> dev;
  dev.reserve(2 * r.size());
  for (const Eigen::Vector2d& v : r) {
    dev.push_back(std::abs(v.x() - median.x()));
    dev.push_back(std::abs(v.y() - median.y()));
  }
  return dev.empty() ? 0.0 : kMadToSigma * Median(std::move(dev));
}

Eigen::Vector2d MedianOf(const std::vector<Eigen::Vector2d>& r) {
  std::vector<double> x, y;
  x.reserve(r.size());
  y.reserve(r.size());
  for (const Eigen::Vector2d& v : r) {
    x.push_back(v.x());
    y.push_back(v.y());
  }
  return Eigen::Vector2d(Median(std::move(x)), Median(std::move(y)));
}

}  // namespace

Status PoseWatchOptions::Check() const {
  if (window_instants < 1) return InvalidArgument("pose watch: window_instants must be >= 1");
  if (min_beads < 3) return InvalidArgument("pose watch: min_beads must be >= 3");
  if (!(false_alarm_probability > 0.0 && false_alarm_probability < 0.5)) {
    return InvalidArgument("pose watch: false_alarm_probability must be in (0, 0.5)");
  }
  if (confirm_instants < 1) return InvalidArgument("pose watch: confirm_instants must be >= 1");
  if (!(systematic_px >= 0.0) || !std::isfinite(systematic_px)) {
    return InvalidArgument("pose watch: systematic_px must be >= 0");
  }
  if (!(min_noise_px > 0.0) || !std::isfinite(min_noise_px)) {
    return InvalidArgument("pose watch: min_noise_px must be > 0");
  }
  if (repair_instants < 1) return InvalidArgument("pose watch: repair_instants must be >= 1");
  return triangulation.Check();
}

PoseWatch::PoseWatch(const Calibration& calibration, const PoseWatchOptions& options)
    : options_(options), cameras_(calibration.cameras), watch_(calibration.cameras.size()) {
  const double threshold = ChiSquareQuantile(2.0, 1.0 - options.false_alarm_probability);
  for (CameraWatch& w : watch_) w.threshold = threshold;
}

StatusOr<PoseWatch> PoseWatch::Create(const Calibration& calibration,
                                      const PoseWatchOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  int calibrated = 0;
  for (const CameraCalibration& c : calibration.cameras) {
    if (!c.calibrated) continue;
    if (!c.intrinsics.AllFinite() || !c.cam_from_world.rotation.coeffs().allFinite() ||
        !c.cam_from_world.translation.allFinite()) {
      return InvalidArgument("pose watch: camera '" + c.camera.id +
                             "' has non-finite calibration parameters");
    }
    ++calibrated;
  }
  if (calibrated < 3) {
    return FailedPrecondition("pose watch: " + std::to_string(calibrated) +
                              " calibrated camera(s); watching a camera needs two others to "
                              "triangulate from");
  }
  return PoseWatch(calibration, options);
}

std::vector<int> PoseWatch::FlaggedCameras() const {
  std::vector<int> out;
  for (size_t c = 0; c < watch_.size(); ++c) {
    if (watch_[c].flagged) out.push_back(static_cast<int>(c));
  }
  return out;
}

bool PoseWatch::Triangulate(const std::vector<BeadPoint>& points, int bead, int skip, int also_skip,
                            Eigen::Vector3d* point_in_world) const {
  std::vector<TriangulationView> views;
  for (const BeadPoint& p : points) {
    const int c = p.camera.value();
    if (p.bead != bead || c == skip || c == also_skip || watch_[c].flagged ||
        !cameras_[c].calibrated) {
      continue;
    }
    views.push_back({&cameras_[c].intrinsics, cameras_[c].cam_from_world, p.uv});
  }
  if (views.size() < 2) return false;
  StatusOr<TriangulatedPoint> t = TriangulatePoint(views, options_.triangulation);
  if (!t.ok()) return false;
  *point_in_world = t->point_in_world;
  return true;
}

std::vector<Eigen::Vector2d> PoseWatch::Residuals(const std::vector<BeadPoint>& points, int camera,
                                                  int excluded) const {
  std::vector<Eigen::Vector2d> out;
  if (!cameras_[camera].calibrated) return out;
  for (const BeadPoint& p : points) {
    if (p.camera.value() != camera) continue;
    Eigen::Vector3d x;
    if (!Triangulate(points, p.bead, camera, excluded, &x)) continue;
    Eigen::Vector2d projected;
    if (!cameras_[camera].intrinsics.Project(cameras_[camera].cam_from_world * x, &projected)) {
      continue;
    }
    out.push_back(p.uv - projected);
  }
  return out;
}

void PoseWatch::ComputeResiduals(Instant* instant) const {
  instant->residuals.assign(cameras_.size(), {});
  for (size_t c = 0; c < cameras_.size(); ++c) {
    instant->residuals[c] = Residuals(instant->points, static_cast<int>(c), -1);
  }
}

size_t PoseWatch::WindowStart() const {
  const size_t window = static_cast<size_t>(options_.window_instants);
  return instants_.size() > window ? instants_.size() - window : 0;
}

bool PoseWatch::Measure(const std::vector<Eigen::Vector2d>& r, CameraWatch* w) const {
  w->num_beads = static_cast<int>(r.size());
  if (w->num_beads < options_.min_beads) {
    w->statistic = 0.0;
    return false;
  }
  w->median_residual_px = MedianOf(r);
  w->noise_px = std::max(options_.min_noise_px, RobustSigma(r, w->median_residual_px));
  // The median of n normal values has variance pi/2 sigma^2 / n; the calibration's systematic
  // error does not average out.
  const double var = 0.5 * kPi * w->noise_px * w->noise_px / w->num_beads +
                     options_.systematic_px * options_.systematic_px;
  w->statistic = w->median_residual_px.squaredNorm() / var;
  return true;
}

void PoseWatch::TestCamera(int camera) {
  std::vector<Eigen::Vector2d> r;
  for (size_t i = WindowStart(); i < instants_.size(); ++i) {
    const std::vector<Eigen::Vector2d>& ri = instants_[i].residuals[camera];
    r.insert(r.end(), ri.begin(), ri.end());
  }
  Measure(r, &watch_[camera]);
}

int PoseWatch::Isolate(int worst, std::string* why) const {
  // Every tested camera is a candidate, not only the failing ones: over a window that the bump
  // splits, the moved camera's median residual grows only once half its beads are moved, while
  // a partner's (larger, spread) residuals move its median sooner.
  struct Score {
    int failing = std::numeric_limits<int>::max();  // Others failing without the candidate.
    double inconsistency = 0.0;                     // The sum of their statistics.
    bool operator<(const Score& o) const {
      return failing != o.failing ? failing < o.failing : inconsistency < o.inconsistency;
    }
  };
  int best = -1;
  Score best_score;
  for (size_t k = 0; k < cameras_.size(); ++k) {
    if (!cameras_[k].calibrated || watch_[k].flagged || watch_[k].num_beads < options_.min_beads) {
      continue;
    }
    Score score{0, 0.0};
    for (size_t j = 0; j < cameras_.size(); ++j) {
      if (j == k || !cameras_[j].calibrated || watch_[j].flagged) continue;
      std::vector<Eigen::Vector2d> r;
      for (size_t i = WindowStart(); i < instants_.size(); ++i) {
        const std::vector<Eigen::Vector2d> ri =
            Residuals(instants_[i].points, static_cast<int>(j), static_cast<int>(k));
        r.insert(r.end(), ri.begin(), ri.end());
      }
      CameraWatch wj = watch_[j];
      if (!Measure(r, &wj)) continue;
      score.inconsistency += wj.statistic;
      if (wj.statistic > wj.threshold) ++score.failing;
    }
    if (score < best_score) {
      best = static_cast<int>(k);
      best_score = score;
    }
  }
  // The camera that explains the others' failures must fail its own test too; until it does
  // (its window still mostly from before the bump), nobody is flagged.
  if (best < 0 || !(watch_[best].statistic > watch_[best].threshold)) return -1;
  *why = best == worst ? ""
                       : fmt::format(
                             "; camera '{}' failed worse, but through the beads this camera "
                             "helped to triangulate: without this one as an anchor the others "
                             "agree (chi-square sum {:.0f})",
                             cameras_[worst].camera.id, best_score.inconsistency);
  return best;
}

Status PoseWatch::AddInstant(const std::vector<BeadPoint>& points) {
  for (const BeadPoint& p : points) {
    if (p.camera.value() < 0 || p.camera.value() >= static_cast<int>(cameras_.size())) {
      return InvalidArgument("pose watch: camera index " + std::to_string(p.camera.value()) +
                             " is not in the calibration");
    }
    if (!p.uv.allFinite()) {
      return InvalidArgument("pose watch: camera '" + cameras_[p.camera.value()].camera.id +
                             "' bead " + std::to_string(p.bead) + " has a non-finite pixel");
    }
  }
  Instant instant;
  instant.id = points.empty() ? InstantId(0) : points.front().instant;
  instant.points = points;
  ComputeResiduals(&instant);
  instants_.push_back(std::move(instant));
  const size_t keep = std::max(options_.window_instants, options_.repair_instants);
  while (instants_.size() > keep) instants_.pop_front();

  int worst = -1;
  for (size_t c = 0; c < cameras_.size(); ++c) {
    if (!cameras_[c].calibrated || watch_[c].flagged) continue;
    if (!instants_.back().residuals[c].empty()) ++watch_[c].instants_seen;
    TestCamera(static_cast<int>(c));
    if (watch_[c].statistic > watch_[c].threshold &&
        (worst < 0 || watch_[c].statistic > watch_[worst].statistic)) {
      worst = static_cast<int>(c);
    }
  }
  // Only the worst camera of an instant counts a failure: a bumped camera also biases the
  // others' anchors a little, and that must not flag them.
  for (size_t c = 0; c < cameras_.size(); ++c) {
    if (watch_[c].flagged) continue;
    watch_[c].failed_in_a_row = static_cast<int>(c) == worst ? watch_[c].failed_in_a_row + 1 : 0;
  }
  if (worst >= 0 && watch_[worst].failed_in_a_row >= options_.confirm_instants) {
    std::string isolation;
    const int moved = Isolate(worst, &isolation);
    if (moved < 0) return Status::Ok();
    const int in_a_row = watch_[worst].failed_in_a_row;
    CameraWatch& w = watch_[moved];
    w.flagged = true;
    w.flagged_at = instants_.back().id;
    w.reason = fmt::format(
        "its beads sit {:.2f} px ({:+.2f}, {:+.2f}) from where the other cameras put them, over "
        "{} beads with {:.2f} px noise (chi-square {:.0f}, limit {:.0f}; the worst camera failed "
        "{} instants in a row{}): the camera has moved since the calibration",
        w.median_residual_px.norm(), w.median_residual_px.x(), w.median_residual_px.y(),
        w.num_beads, w.noise_px, w.statistic, w.threshold, in_a_row, isolation);
    // Without it as an anchor, the others' residuals are computed again.
    for (Instant& in : instants_) ComputeResiduals(&in);
    for (size_t c = 0; c < cameras_.size(); ++c) {
      if (!watch_[c].flagged) watch_[c].failed_in_a_row = 0;
    }
  }
  return Status::Ok();
}

StatusOr<PoseRepair> PoseWatch::RepairPose(int camera) const {
  if (camera < 0 || camera >= static_cast<int>(cameras_.size())) {
    return InvalidArgument("pose watch: camera index " + std::to_string(camera) +
                           " is not in the calibration");
  }
  const CameraCalibration& cam = cameras_[camera];
  // Anchored points: the beads of the latest instants triangulated without this camera.
  std::vector<std::pair<Eigen::Vector3d, Eigen::Vector2d>> data;
  const size_t first = instants_.size() > static_cast<size_t>(options_.repair_instants)
                           ? instants_.size() - options_.repair_instants
                           : 0;
  for (size_t i = first; i < instants_.size(); ++i) {
    for (const BeadPoint& p : instants_[i].points) {
      if (p.camera.value() != camera) continue;
      Eigen::Vector3d x;
      if (Triangulate(instants_[i].points, p.bead, camera, -1, &x)) data.emplace_back(x, p.uv);
    }
  }
  if (static_cast<int>(data.size()) < options_.min_beads) {
    return FailedPrecondition(fmt::format(
        "pose watch: camera '{}' has {} beads triangulated by the other cameras in the latest {} "
        "instants; its pose needs at least {}",
        cam.camera.id, data.size(), options_.repair_instants, options_.min_beads));
  }
  Eigen::Quaterniond q = cam.cam_from_world.rotation.normalized();
  Eigen::Vector3d t = cam.cam_from_world.translation;
  // Two passes: the first at the window's noise, the second at the noise of the first's fit.
  double sigma = std::max(options_.min_noise_px, watch_[camera].noise_px);
  double rms = 0.0;
  for (int pass = 0; pass < 2; ++pass) {
    ceres::Problem problem;
    for (const auto& [x, uv] : data) {
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AnchoredPointCost, 2, 4, 3>(
                                   new AnchoredPointCost(cam.intrinsics, x, uv, sigma)),
                               new ceres::HuberLoss(3.0), q.coeffs().data(), t.data());
    }
    problem.SetManifold(q.coeffs().data(), new ceres::EigenQuaternionManifold);
    ceres::Solver::Options so;
    so.max_num_iterations = 50;
    so.function_tolerance = 1e-12;
    so.parameter_tolerance = 1e-12;
    so.linear_solver_type = ceres::DENSE_QR;
    ceres::Solver::Summary summary;
    ceres::Solve(so, &problem, &summary);
    if (!summary.IsSolutionUsable()) {
      return FailedPrecondition("pose watch: the pose of camera '" + cam.camera.id +
                                "' did not converge: " + summary.message);
    }
    std::vector<Eigen::Vector2d> r;
    Rigid3d pose(q, t);
    for (const auto& [x, uv] : data) {
      Eigen::Vector2d pixel;
      if (cam.intrinsics.Project(pose * x, &pixel)) r.push_back(uv - pixel);
    }
    double sum = 0.0;
    for (const Eigen::Vector2d& v : r) sum += v.squaredNorm();
    rms = r.empty() ? 0.0 : std::sqrt(sum / (2.0 * r.size()));
    sigma = std::max(options_.min_noise_px, RobustSigma(r, Eigen::Vector2d::Zero()));
    if (pass == 1) {
      // Covariance of the whitened problem: (J^T J)^-1 in the tangent space (rotation on the
      // left, as EigenQuaternionManifold), without the robust loss.
      ceres::Problem::EvaluateOptions eo;
      eo.apply_loss_function = false;
      eo.parameter_blocks = {q.coeffs().data(), t.data()};
      ceres::CRSMatrix jac;
      problem.Evaluate(eo, nullptr, nullptr, nullptr, &jac);
      Eigen::MatrixXd j = Eigen::MatrixXd::Zero(jac.num_rows, jac.num_cols);
      for (int row = 0; row < jac.num_rows; ++row) {
        for (int k = jac.rows[row]; k < jac.rows[row + 1]; ++k) j(row, jac.cols[k]) = jac.values[k];
      }
      const Eigen::Matrix<double, 6, 6> info = j.transpose() * j;
      Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 6, 6>> eig(info);
      if (!(eig.eigenvalues().minCoeff() > 1e-12 * eig.eigenvalues().maxCoeff())) {
        return FailedPrecondition("pose watch: the beads do not determine the pose of camera '" +
                                  cam.camera.id + "' (degenerate geometry)");
      }
      PoseRepair out;
      out.camera = camera;
      out.cam_from_world = Rigid3d(q.normalized(), t);
      out.pose_covariance = info.inverse();
      out.rms_px = rms;
      out.num_beads = static_cast<int>(data.size());
      out.rotation_change_deg =
          cam.cam_from_world.rotation.angularDistance(out.cam_from_world.rotation) / kDegToRad;
      const Eigen::Vector3d c0 = cam.cam_from_world.Inverse().translation;
      const Eigen::Vector3d c1 = out.cam_from_world.Inverse().translation;
      out.center_change_m = (c1 - c0).norm();
      out.message = fmt::format(
          "camera '{}' re-solved from {} beads with the other cameras as anchors: rotated "
          "{:.3f} deg, centre moved {:.1f} mm, rms {:.2f} px",
          cam.camera.id, out.num_beads, out.rotation_change_deg, 1e3 * out.center_change_m, rms);
      return out;
    }
  }
  return Internal("pose watch: unreachable");
}

}  // namespace plumb
