// SPDX-License-Identifier: Apache-2.0
// Refinement, covariance and linear distortion of the known-target problem (see
// target_bundle.h).
#include "solver/plane/target_bundle.h"

#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <fmt/format.h>

#include <Eigen/QR>
#include <cmath>
#include <limits>
#include <memory>

#include "solver/logging.h"
#include "solver/math/information.h"
#include "solver/plane/target_reprojection_cost.h"

namespace plumb {
namespace {

constexpr const char* kLogCategory = "target";
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
constexpr const char* kParamNames[10] = {"fx", "fy", "cx", "cy", "skew",
                                         "k1", "k2", "p1", "p2", "k3"};

int CountTrue(const DistortionSet& set) {
  int n = 0;
  for (bool b : set) n += b ? 1 : 0;
  return n;
}

int FreeIntrinsics(const TargetCamera& c) { return c.fix_skew ? 4 : 5; }

// Which cameras and placements have observations (the others have no parameters).
struct Usage {
  std::vector<bool> camera;
  std::vector<bool> placement;
};

Usage FindUsage(const TargetBundleProblem& p) {
  Usage u;
  u.camera.assign(p.cameras.size(), false);
  u.placement.assign(p.ref_from_target.size(), false);
  for (const TargetObservation& o : p.observations) {
    u.camera[o.camera] = true;
    u.placement[o.placement] = true;
  }
  return u;
}

// Camera-frame point of an observation.
Eigen::Vector3d PointInCamera(const TargetBundleProblem& p, const TargetObservation& o) {
  return p.cameras[o.camera].cam_from_ref *
         (p.ref_from_target[o.placement] * p.target_points[o.point]);
}

}  // namespace

Status TargetBundleProblem::Check() const {
  if (placement_fixed.size() != ref_from_target.size()) {
    return InvalidArgument("target bundle: placement_fixed does not match the placements");
  }
  for (size_t i = 0; i < target_points.size(); ++i) {
    if (!target_points[i].allFinite()) {
      return InvalidArgument("target bundle: target point " + std::to_string(i) + " is not finite");
    }
  }
  int gauges = 0;
  for (const TargetCamera& c : cameras) {
    gauges += c.pose_fixed ? 1 : 0;
    if (!c.intrinsics.AllFinite()) return InvalidArgument("target bundle: non-finite camera");
  }
  for (bool b : placement_fixed) gauges += b ? 1 : 0;
  if (gauges != 1) {
    return InvalidArgument(
        "target bundle: exactly one camera or placement must be fixed (the "
        "gauge), got " +
        std::to_string(gauges));
  }
  for (size_t i = 0; i < observations.size(); ++i) {
    const TargetObservation& o = observations[i];
    if (o.camera < 0 || o.camera >= static_cast<int>(cameras.size()) || o.placement < 0 ||
        o.placement >= static_cast<int>(ref_from_target.size()) || o.point < 0 ||
        o.point >= static_cast<int>(target_points.size())) {
      return InvalidArgument("target bundle: observation " + std::to_string(i) +
                             " has an index out of range");
    }
    if (!o.uv.allFinite()) {
      return InvalidArgument("target bundle: observation " + std::to_string(i) + " is not finite");
    }
  }
  return Status::Ok();
}

int TargetBundleProblem::NumFreeParameters() const {
  const Usage u = FindUsage(*this);
  int n = 0;
  for (size_t c = 0; c < cameras.size(); ++c) {
    if (!u.camera[c]) continue;
    n += FreeIntrinsics(cameras[c]) + CountTrue(cameras[c].estimate);
    n += cameras[c].pose_fixed ? 0 : 6;
  }
  for (size_t i = 0; i < ref_from_target.size(); ++i) {
    if (u.placement[i] && !placement_fixed[i]) n += 6;
  }
  return n;
}

Status TargetBundleOptions::Check() const {
  if (max_iterations < 0) return InvalidArgument("target bundle: max_iterations must be >= 0");
  if (!(function_tolerance >= 0.0) || !(gradient_tolerance >= 0.0) ||
      !(parameter_tolerance >= 0.0)) {
    return InvalidArgument("target bundle: tolerances must be >= 0");
  }
  if (num_threads < 1) return InvalidArgument("target bundle: num_threads must be >= 1");
  return Status::Ok();
}

StatusOr<TargetBundleSummary> RefineTargetBundle(TargetBundleProblem* problem,
                                                 const TargetBundleOptions& options) {
  PLUMB_RETURN_IF_ERROR(options.Check());
  PLUMB_RETURN_IF_ERROR(problem->Check());
  TargetBundleSummary out;
  if (problem->observations.empty()) {
    out.message = "no observation to refine";
    return out;
  }
  const size_t nc = problem->cameras.size();
  std::vector<std::array<double, kNumIntrinsicParams>> intrinsics(nc);
  std::vector<std::array<double, kNumDistortionParams>> distortion(nc);
  for (size_t c = 0; c < nc; ++c) {
    intrinsics[c] = problem->cameras[c].intrinsics.IntrinsicParams();
    distortion[c] = problem->cameras[c].intrinsics.dist;
  }
  ceres::Problem::Options problem_options;
  problem_options.manifold_ownership = ceres::DO_NOT_TAKE_OWNERSHIP;
  ceres::Problem ceres_problem(problem_options);
  for (const TargetObservation& o : problem->observations) {
    TargetCamera& cam = problem->cameras[o.camera];
    Rigid3d& place = problem->ref_from_target[o.placement];
    ceres_problem.AddResidualBlock(
        TargetReprojectionError::Create(problem->target_points[o.point], o.uv), nullptr,
        intrinsics[o.camera].data(), distortion[o.camera].data(),
        cam.cam_from_ref.rotation.coeffs().data(), cam.cam_from_ref.translation.data(),
        place.rotation.coeffs().data(), place.translation.data());
  }
  ceres::EigenQuaternionManifold quaternion;
  ceres::SubsetManifold skew_fixed(kNumIntrinsicParams, {kSkew});
  std::vector<std::unique_ptr<ceres::SubsetManifold>> distortion_manifolds;
  const Usage usage = FindUsage(*problem);
  for (size_t c = 0; c < nc; ++c) {
    if (!usage.camera[c]) continue;
    TargetCamera& cam = problem->cameras[c];
    if (cam.fix_skew) ceres_problem.SetManifold(intrinsics[c].data(), &skew_fixed);
    std::vector<int> held;
    for (int d = 0; d < kNumDistortionParams; ++d) {
      if (!cam.estimate[d]) held.push_back(d);
    }
    if (held.size() == kNumDistortionParams) {
      ceres_problem.SetParameterBlockConstant(distortion[c].data());
    } else if (!held.empty()) {
      distortion_manifolds.push_back(
          std::make_unique<ceres::SubsetManifold>(kNumDistortionParams, held));
      ceres_problem.SetManifold(distortion[c].data(), distortion_manifolds.back().get());
    }
    double* q = cam.cam_from_ref.rotation.coeffs().data();
    ceres_problem.SetManifold(q, &quaternion);
    if (cam.pose_fixed) {
      ceres_problem.SetParameterBlockConstant(q);
      ceres_problem.SetParameterBlockConstant(cam.cam_from_ref.translation.data());
    }
  }
  for (size_t i = 0; i < problem->ref_from_target.size(); ++i) {
    if (!usage.placement[i]) continue;
    Rigid3d& place = problem->ref_from_target[i];
    ceres_problem.SetManifold(place.rotation.coeffs().data(), &quaternion);
    if (problem->placement_fixed[i]) {
      ceres_problem.SetParameterBlockConstant(place.rotation.coeffs().data());
      ceres_problem.SetParameterBlockConstant(place.translation.data());
    }
  }
  ceres::Solver::Options solver_options;
  solver_options.linear_solver_type = ceres::DENSE_SCHUR;
  solver_options.max_num_iterations = options.max_iterations;
  solver_options.function_tolerance = options.function_tolerance;
  solver_options.gradient_tolerance = options.gradient_tolerance;
  solver_options.parameter_tolerance = options.parameter_tolerance;
  solver_options.num_threads = options.num_threads;
  solver_options.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver_options, &ceres_problem, &summary);
  PLUMB_LOG(kDebug, kLogCategory) << summary.BriefReport();
  out.iterations = static_cast<int>(summary.iterations.size()) - 1;
  out.initial_cost = summary.initial_cost;
  out.final_cost = summary.final_cost;
  for (size_t c = 0; c < nc; ++c) {
    problem->cameras[c].intrinsics.SetIntrinsicParams(intrinsics[c].data());
    problem->cameras[c].intrinsics.dist = distortion[c];
    problem->cameras[c].cam_from_ref.rotation.normalize();
  }
  for (Rigid3d& place : problem->ref_from_target) place.rotation.normalize();
  out.success = summary.IsSolutionUsable() && summary.termination_type != ceres::NO_CONVERGENCE;
  out.message = (out.success ? "converged: " : "did not converge: ") + summary.message;
  if (summary.termination_type == ceres::NO_CONVERGENCE) {
    out.message = "no convergence in " + std::to_string(options.max_iterations) + " iterations";
  }
  return out;
}

TargetResiduals ComputeTargetResiduals(const TargetBundleProblem& p) {
  TargetResiduals r;
  std::vector<double> cam_sum(p.cameras.size(), 0.0), place_sum(p.ref_from_target.size(), 0.0);
  std::vector<int> cam_n(p.cameras.size(), 0), place_n(p.ref_from_target.size(), 0);
  for (const TargetObservation& o : p.observations) {
    Eigen::Vector2d px;
    if (!p.cameras[o.camera].intrinsics.Project(PointInCamera(p, o), &px)) {
      ++r.num_behind;
      continue;
    }
    const double e2 = (px - o.uv).squaredNorm();
    r.sum_squared += e2;
    cam_sum[o.camera] += e2;
    place_sum[o.placement] += e2;
    ++cam_n[o.camera];
    ++place_n[o.placement];
    ++r.num_observations;
  }
  // Per point (sqrt(mean(dx^2 + dy^2))), the meaning of rms_px everywhere in plumb.
  auto rms = [](double sum, int n) { return n > 0 ? std::sqrt(sum / n) : kNaN; };
  r.rms_px = rms(r.sum_squared, r.num_observations);
  for (size_t c = 0; c < p.cameras.size(); ++c) {
    r.camera_rms_px.push_back(rms(cam_sum[c], cam_n[c]));
  }
  for (size_t i = 0; i < p.ref_from_target.size(); ++i) {
    r.placement_rms_px.push_back(rms(place_sum[i], place_n[i]));
  }
  return r;
}

double EstimateNoiseSigma(const TargetBundleProblem& problem) {
  const TargetResiduals r = ComputeTargetResiduals(problem);
  const int dof = 2 * r.num_observations - problem.NumFreeParameters();
  return dof > 0 ? std::sqrt(r.sum_squared / dof) : kNaN;
}

namespace {

// Column layout of the free parameters for the covariance: per camera the free intrinsics, the
// estimated distortion, the pose (rotation on the left, full angle; translation); per free
// placement its pose.
struct Layout {
  std::vector<std::array<int, 10>> camera_param;  // Column of fx..k3, -1 when fixed.
  std::vector<int> camera_pose;                   // First column of the pose, -1 when fixed.
  std::vector<int> placement_pose;
  int size = 0;
};

Layout MakeLayout(const TargetBundleProblem& p) {
  const Usage u = FindUsage(p);
  Layout l;
  l.camera_param.resize(p.cameras.size());
  l.camera_pose.assign(p.cameras.size(), -1);
  l.placement_pose.assign(p.ref_from_target.size(), -1);
  for (size_t c = 0; c < p.cameras.size(); ++c) {
    l.camera_param[c].fill(-1);
    if (!u.camera[c]) continue;
    for (int k = 0; k < kNumIntrinsicParams; ++k) {
      if (k == kSkew && p.cameras[c].fix_skew) continue;
      l.camera_param[c][k] = l.size++;
    }
    for (int d = 0; d < kNumDistortionParams; ++d) {
      if (p.cameras[c].estimate[d]) l.camera_param[c][5 + d] = l.size++;
    }
    if (!p.cameras[c].pose_fixed) {
      l.camera_pose[c] = l.size;
      l.size += 6;
    }
  }
  for (size_t i = 0; i < p.ref_from_target.size(); ++i) {
    if (!u.placement[i] || p.placement_fixed[i]) continue;
    l.placement_pose[i] = l.size;
    l.size += 6;
  }
  return l;
}

// d(quaternion)/d(omega) for a rotation omega (full angle) applied on the left, from Ceres'
// Plus, whose tangent is half the rotation angle.
Eigen::Matrix<double, 4, 3, Eigen::RowMajor> QuaternionLeftJacobian(const Eigen::Quaterniond& q) {
  Eigen::Matrix<double, 4, 3, Eigen::RowMajor> j;
  ceres::EigenQuaternionManifold().PlusJacobian(q.coeffs().data(), j.data());
  return 0.5 * j;
}

}  // namespace

StatusOr<TargetCovariance> ComputeTargetCovariance(const TargetBundleProblem& p,
                                                   const TargetCovarianceOptions& options) {
  PLUMB_RETURN_IF_ERROR(p.Check());
  const Layout layout = MakeLayout(p);
  TargetCovariance out;
  out.sigma_px = options.sigma_px > 0.0 ? options.sigma_px : EstimateNoiseSigma(p);
  if (!std::isfinite(out.sigma_px)) {
    return FailedPrecondition("no redundancy: as many parameters as measurements");
  }
  Eigen::MatrixXd info = Eigen::MatrixXd::Zero(layout.size, layout.size);
  std::vector<int> cols;
  Eigen::Matrix<double, 2, Eigen::Dynamic> jl;
  for (const TargetObservation& o : p.observations) {
    const TargetCamera& cam = p.cameras[o.camera];
    const Rigid3d& place = p.ref_from_target[o.placement];
    std::unique_ptr<ceres::CostFunction> cost(
        TargetReprojectionError::Create(p.target_points[o.point], o.uv));
    const auto intr = cam.intrinsics.IntrinsicParams();
    const double* blocks[] = {intr.data(),
                              cam.intrinsics.dist.data(),
                              cam.cam_from_ref.rotation.coeffs().data(),
                              cam.cam_from_ref.translation.data(),
                              place.rotation.coeffs().data(),
                              place.translation.data()};
    Eigen::Matrix<double, 2, 5, Eigen::RowMajor> j_intr, j_dist;
    Eigen::Matrix<double, 2, 4, Eigen::RowMajor> j_cq, j_pq;
    Eigen::Matrix<double, 2, 3, Eigen::RowMajor> j_ct, j_pt;
    double* jac[] = {j_intr.data(), j_dist.data(), j_cq.data(),
                     j_ct.data(),   j_pq.data(),   j_pt.data()};
    double residual[2];
    if (!cost->Evaluate(blocks, residual, jac)) {
      return FailedPrecondition("a target point is not in front of its camera");
    }
    cols.clear();
    jl.resize(2, 22);
    int n = 0;
    auto add = [&](int col, const Eigen::Vector2d& column) {
      if (col < 0) return;
      cols.push_back(col);
      jl.col(n++) = column;
    };
    for (int k = 0; k < 5; ++k) add(layout.camera_param[o.camera][k], j_intr.col(k));
    for (int k = 0; k < 5; ++k) add(layout.camera_param[o.camera][5 + k], j_dist.col(k));
    if (layout.camera_pose[o.camera] >= 0) {
      const Eigen::Matrix<double, 2, 3> jr =
          j_cq * QuaternionLeftJacobian(cam.cam_from_ref.rotation);
      for (int k = 0; k < 3; ++k) add(layout.camera_pose[o.camera] + k, jr.col(k));
      for (int k = 0; k < 3; ++k) add(layout.camera_pose[o.camera] + 3 + k, j_ct.col(k));
    }
    if (layout.placement_pose[o.placement] >= 0) {
      const Eigen::Matrix<double, 2, 3> jr = j_pq * QuaternionLeftJacobian(place.rotation);
      for (int k = 0; k < 3; ++k) add(layout.placement_pose[o.placement] + k, jr.col(k));
      for (int k = 0; k < 3; ++k) add(layout.placement_pose[o.placement] + 3 + k, j_pt.col(k));
    }
    const Eigen::MatrixXd local = jl.leftCols(n).transpose() * jl.leftCols(n);
    for (int a = 0; a < n; ++a) {
      for (int b = 0; b < n; ++b) info(cols[a], cols[b]) += local(a, b);
    }
    out.num_residuals += 2;
  }
  out.num_parameters = layout.size;
  const InformationInverse inverse =
      InvertInformation(info, out.sigma_px * out.sigma_px, options.min_reciprocal_condition);
  out.reciprocal_condition = inverse.reciprocal_condition;
  if (inverse.outcome == InformationInverse::Outcome::kNoInformation) {
    return FailedPrecondition("a parameter has no information at all");
  }
  if (inverse.outcome == InformationInverse::Outcome::kSingular) {
    // Name the camera parameter that dominates the weakest direction.
    const Eigen::VectorXd& weak = inverse.weakest_direction;
    std::string name = "a pose";
    double best = 0.0;
    for (size_t c = 0; c < p.cameras.size(); ++c) {
      for (int k = 0; k < 10; ++k) {
        const int col = layout.camera_param[c][k];
        if (col >= 0 && std::abs(weak(col)) > best) {
          best = std::abs(weak(col));
          name = std::string(kParamNames[k]) + " of camera " + std::to_string(c);
        }
      }
    }
    return FailedPrecondition("the data do not determine every parameter (reciprocal condition " +
                              fmt::format("{:.4g}", out.reciprocal_condition) +
                              "; weakest direction mostly " + name + ")");
  }
  const Eigen::MatrixXd& cov = inverse.covariance;
  for (size_t c = 0; c < p.cameras.size(); ++c) {
    Eigen::Matrix<double, 10, 10> cc = Eigen::Matrix<double, 10, 10>::Zero();
    for (int a = 0; a < 10; ++a) {
      for (int b = 0; b < 10; ++b) {
        const int ca = layout.camera_param[c][a], cb = layout.camera_param[c][b];
        if (ca >= 0 && cb >= 0) cc(a, b) = cov(ca, cb);
      }
    }
    out.cameras.push_back(IntrinsicsCovariance::FromMatrix(cc));
    Eigen::Matrix<double, 6, 6> pc = Eigen::Matrix<double, 6, 6>::Zero();
    if (layout.camera_pose[c] >= 0) {
      pc = cov.block<6, 6>(layout.camera_pose[c], layout.camera_pose[c]);
    }
    out.pose_covariance.push_back(pc);
  }
  return out;
}

Status EstimateDistortionLinear(TargetBundleProblem* problem, int camera) {
  if (camera < 0 || camera >= static_cast<int>(problem->cameras.size())) {
    return InvalidArgument("linear distortion: camera index out of range");
  }
  TargetCamera& cam = problem->cameras[camera];
  std::vector<int> free;
  for (int d = 0; d < kNumDistortionParams; ++d) {
    if (cam.estimate[d]) free.push_back(d);
  }
  if (free.empty()) return Status::Ok();
  const CameraIntrinsics& k = cam.intrinsics;
  std::vector<Eigen::RowVectorXd> rows;
  std::vector<double> rhs;
  for (const TargetObservation& o : problem->observations) {
    if (o.camera != camera) continue;
    const Eigen::Vector3d x_cam = PointInCamera(*problem, o);
    if (!(x_cam.z() > 0.0)) continue;
    const double x = x_cam.x() / x_cam.z(), y = x_cam.y() / x_cam.z();
    const double r2 = x * x + y * y;
    // The distortion of normalized coordinates, one column per coefficient (camera_model.h):
    // delta_x, delta_y for k1 k2 p1 p2 k3.
    const double dx[5] = {x * r2, x * r2 * r2, 2 * x * y, r2 + 2 * x * x, x * r2 * r2 * r2};
    const double dy[5] = {y * r2, y * r2 * r2, r2 + 2 * y * y, 2 * x * y, y * r2 * r2 * r2};
    // Pixel offsets: du = fx delta_x + skew delta_y, dv = fy delta_y (2.15, 2.16 for k1 k2).
    Eigen::RowVectorXd ru(free.size()), rv(free.size());
    for (size_t j = 0; j < free.size(); ++j) {
      ru(j) = k.fx * dx[free[j]] + k.skew * dy[free[j]];
      rv(j) = k.fy * dy[free[j]];
    }
    const Eigen::Vector2d ideal(k.fx * x + k.skew * y + k.cx, k.fy * y + k.cy);
    rows.push_back(ru);
    rhs.push_back(o.uv.x() - ideal.x());
    rows.push_back(rv);
    rhs.push_back(o.uv.y() - ideal.y());
  }
  Eigen::MatrixXd d(rows.size(), free.size());
  Eigen::VectorXd b(rows.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    d.row(r) = rows[r];
    b(r) = rhs[r];
  }
  const Eigen::ColPivHouseholderQR<Eigen::MatrixXd> qr(d);
  if (qr.rank() < static_cast<int>(free.size())) {
    return FailedPrecondition("linear distortion: the points do not determine " +
                              DistortionModelName(cam.estimate) + " (too few or too central)");
  }
  const Eigen::VectorXd k_est = qr.solve(b);
  for (int dd = 0; dd < kNumDistortionParams; ++dd) cam.intrinsics.dist[dd] = 0.0;
  for (size_t j = 0; j < free.size(); ++j) cam.intrinsics.dist[free[j]] = k_est(j);
  return Status::Ok();
}

DistortionFit TargetModelFit::ForSelection() const {
  DistortionFit out;
  out.success = status.ok() && summary.success;
  out.message = status.ok() ? summary.message : status.message();
  if (out.success) {
    out.sum_squared = ComputeTargetResiduals(problem).sum_squared;
    out.sigma_px = EstimateNoiseSigma(problem);
  }
  return out;
}

TargetModelFit FitTargetModel(TargetBundleProblem start, const DistortionSet& estimate, bool refine,
                              const TargetBundleOptions& options,
                              const std::string& no_refine_message) {
  TargetModelFit fit;
  fit.problem = std::move(start);
  // Refines and records the summary; false (with fit.status set) when the solve failed.
  auto refine_all = [&]() {
    StatusOr<TargetBundleSummary> s = RefineTargetBundle(&fit.problem, options);
    if (!s.ok()) {
      fit.status = s.status();
      return false;
    }
    fit.summary = *s;
    return true;
  };
  for (TargetCamera& c : fit.problem.cameras) {
    c.estimate = DistortionSet{};
    c.intrinsics.dist = {};
  }
  if (refine && !refine_all()) return fit;
  for (size_t c = 0; c < fit.problem.cameras.size(); ++c) {
    fit.problem.cameras[c].estimate = estimate;
    fit.status = EstimateDistortionLinear(&fit.problem, static_cast<int>(c));
    if (!fit.status.ok()) return fit;
  }
  if (!refine) {
    fit.summary = TargetBundleSummary{};
    fit.summary.success = true;
    fit.summary.message = no_refine_message;
    return fit;
  }
  refine_all();
  return fit;
}

StatusOr<TargetModelChoice> ChooseTargetModel(const TargetBundleProblem& start,
                                              const DistortionSet& largest, bool select,
                                              double test_level, bool refine,
                                              const TargetBundleOptions& options,
                                              const std::string& no_refine_message) {
  TargetModelChoice choice;
  if (select && refine) {
    std::vector<TargetModelFit> fits;
    DistortionSelection sel = SelectDistortion(
        largest, DistortionSelectionOptions{test_level}, [&](const DistortionSet& s) {
          fits.push_back(FitTargetModel(start, s, refine, options, no_refine_message));
          return fits.back().ForSelection();
        });
    if (sel.chosen < 0) return FailedPrecondition(sel.verdict);
    choice.fit = std::move(fits[static_cast<size_t>(sel.chosen)]);
    choice.selection = std::move(sel.verdict);
    choice.candidates = std::move(sel.candidates);
    return choice;
  }
  choice.fit = FitTargetModel(start, largest, refine, options, no_refine_message);
  if (!choice.fit.status.ok()) return choice.fit.status;
  choice.selection = "fixed by the options";
  return choice;
}

}  // namespace plumb
